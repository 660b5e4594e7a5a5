# malformed fixture: a key the format does not have
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
static: ["../simple/simple.obj"]
colour: red
