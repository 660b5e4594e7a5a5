format: ugvreg-calibration-1
T_base_lidar: {translation_m: [0.0000, 0.0000, 0.8500], rotation_xyzw: [0.0000000, 0.0000000, 0.0000000, 1.0000000]}
lidar: {model: HDL-32E, rotation_hz: 10}
