# Overlay of config/sim.yaml for the thesis's ch. 7 robot (Sec. 7.3.1): the Roomba's "laser" is an Asus Xtion Pro
# Live depth camera, about 58 degrees wide and useful to about 4 m, one row of its 640 columns as a scan. Give it
# after sim.yaml: --params-file config/sim.yaml --params-file config/sim_xtion.yaml.
# The minimum range stays at sim.yaml's 0.2 m (the Xtion sees nothing nearer than about 0.5 m): the simulated rays
# start at scan_min_range_m, and one that started beyond a wall the robot stands close to could see through it.
# The localizer takes the beam count and angles from the scan and caps its laser_max_range at the scan's range_max.
/**:
  ros__parameters:
    scan_beams: 640
    scan_fov_deg: 58.0
    scan_max_range_m: 4.0
    scan_noise_m: 0.01
