# malformed fixture: no static key
format: ugvreg-scene-1
bounds_m: [0, 0, 10, 10]
