# malformed fixture: a static OBJ that does not exist
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
static: ["nowhere.obj"]
