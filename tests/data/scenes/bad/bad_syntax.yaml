# malformed fixture: unterminated flow sequence
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
static: ["../simple/simple.obj"
