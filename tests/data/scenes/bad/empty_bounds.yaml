# malformed fixture: xmin > xmax
format: ugvreg-scene-1
bounds_m: [10, 0, 0, 10]
static: ["../simple/simple.obj"]
