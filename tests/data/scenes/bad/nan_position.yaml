# malformed fixture: a NaN position
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
static: ["../simple/simple.obj"]
object_meshes: {wall: "../simple/simple.obj"}
objects:
  - {id: a, mesh: wall, position_m: [.nan, 2], yaw_deg: 0}
