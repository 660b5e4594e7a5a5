# malformed fixture: a static OBJ that is malformed
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
static: ["unknown_material.obj"]
