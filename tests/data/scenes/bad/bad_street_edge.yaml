# malformed fixture: a street edge to a node that does not exist
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
static: ["../simple/simple.obj"]
streets:
  road_width_m: 8
  nodes_m: [[0, 0], [5, 0]]
  edges: [[0, 5]]
