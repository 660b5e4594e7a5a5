# malformed fixture: an object whose mesh is not in object_meshes
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
static: ["../simple/simple.obj"]
object_meshes: {wall: "../simple/simple.obj"}
objects:
  - {id: a, mesh: tower, position_m: [1, 2], yaw_deg: 0}
