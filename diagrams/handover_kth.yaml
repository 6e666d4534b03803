# The dual-arm hand-over with a recorded giver: handover-drake run diagrams/handover_kth.yaml
# As diagrams/handover.yaml, but the person's hand replays the KTH giver's recorded path
# (diagrams/givers/kth_baton.csv, see diagrams/givers/README.md) instead of the minimum-jerk
# approach: from carrier.start_time the hand follows the path, turned and moved so that it
# approaches from +x and ends at the hand-over zone centre (align: auto), and holds its last
# sample until the robots take the box.  The recording ends at the taker's grip, with the hand
# still moving at 0.16 m/s.  No sway, so the box follows the recording alone.
duration: 14.0
seed: 0
mocap:
  rate: 240.0               # Hz (the paper's OptiTrack)
  noise_std: 0.002          # m per axis and marker (markers independent)
  dropout_probability: 0.005
  occluded_dropout_probability: 0.05   # the paddles hide markers when they are on the box
  outlier_probability: 0.0
estimator:
  window_size: 15           # T_k (paper Section IV)
  mode: normal              # d * T_k = 90 >= 50: the paper's normal reading
  # delta over the stacked two-paddle distance: sqrt(2) x (0.17 m marker offset + 2 mm)
  contact_distance: 0.24324
selector: !ConfidenceSelector
  confidence: 0.99          # delta_p (paper Section IV)
  release: true             # break contact on the lower-bound separation probability
carrier:
  start_time: 0.3           # s: the path's first sample is held until then
  sway_amplitude: 0.0       # m: follow the recording alone
  path:
    file: givers/kth_baton.csv   # beside this file, else in the packaged diagrams/ folder
    align: auto             # end at the hand-over zone centre, approach from +x
    time_scale: 1.0         # as fast as recorded (3.2 s)
  push_force: [0.0, 0.0, 0.0]
task:
  place_position: [0.5, 0.0, 0.127]
free_space:
  # Grasp on the move (issue 23): at the default 8 rad/s the filter's velocity and acceleration
  # estimates of a hand swaying at 0.9 Hz lag 70-105 degrees, and the virtual object fed forward
  # with them overshoots the sway twice over, so the paddles never matched the box's speed.
  filter_bandwidth: 25.0        # rad/s: follows a hand's sway up to ~1.2 Hz
  object_gain: 10.0             # 1/s
  coordination_radius: 0.08     # gamma = 1 within 8 cm of the hand-over point
  coordination_sharpness: 30.0
  standoff: -0.004              # close to 4 mm inside the faces (a light press)
  approach:                     # along the grasp normals (free_space/normal_approach.py)
    pregrasp_standoff: 0.06     # hover 6 cm outside the faces until aligned
    lateral_tolerance: 0.01     # close only within 1 cm of the face centres,
    speed_tolerance: 0.05       # moving with the box within 5 cm/s,
    relative_speed_time: 0.05   # s: judged on the paddle-minus-box velocity low-passed (not the estimate's noise)
    orientation_tolerance: 0.087  # and within 5 degrees of its orientation
    closing_speed: 0.1          # m/s, slowing to
    touch_speed: 0.05           # m/s over the last touch_zone (8 mm) and into the face
    dodge_speed: 0.3            # m/s: a faster box's path is cleared sideways (see the docstring)
