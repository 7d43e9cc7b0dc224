# Defaults of the bag_player node (cleanbot_slam). `source` has no default: give a TUM folder or a bag.
/**:
  ros__parameters:
    source: ""
    rate: 1.0
    lock_step: false
    lock_step_timeout_s: 30.0
    max_frames: 0
    wait_for_subscribers: 1
    start_delay_s: 0.5
    camera: ""
    cameras_file: ""
    frame_id: openni_rgb_optical_frame
