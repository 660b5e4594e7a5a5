format: ugvreg-map-1
resolution_m: 0.500000
origin_x_m: 0.0000
origin_y_m: 60.0000
width_px: 120
height_px: 120
