# A tiny example of the ugvreg scene format (docs/SCENES.md): a 24 m x 24 m site with a road
# along its south edge, a kerbed sidewalk, lawns, a U-shaped building around a courtyard with
# one tree, and one parked car. The meshes are written by make_courtyard.py.
format: ugvreg-scene-1
bounds_m: [0, 0, 24, 24]           # xmin, ymin, xmax, ymax in the world frame (x east, y north)
static: ["static.obj"]             # merged into one static mesh
object_meshes:                     # prototypes in their own frame (x forward, z up)
  car_red: "objects/car_red.obj"
objects:                           # movable objects: a mesh placed at an xy position and a yaw
  - {id: "car_0", mesh: "car_red", position_m: [12.0, 1.6], yaw_deg: 0.0}
streets:                           # the street centre-line graph the robot drives on
  road_width_m: 7.0
  nodes_m:
    - [2.0, 3.5]
    - [22.0, 3.5]
  edges:
    - [0, 1]
