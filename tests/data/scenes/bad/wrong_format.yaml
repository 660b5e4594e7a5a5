# malformed fixture: another format version
format: ugvreg-scene-2
bounds_m: [0, 0, 10, 10]
static: ["../simple/simple.obj"]
