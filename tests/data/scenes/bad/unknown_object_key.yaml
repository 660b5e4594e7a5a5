# malformed fixture: an object with a key the format does not have
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
static: ["../simple/simple.obj"]
object_meshes: {wall: "../simple/simple.obj"}
objects:
  - {id: a, mesh: wall, position_m: [1, 2], yaw_deg: 0, speed: 3}
