# The paper's whole experiment (Section IV, Fig. 4): handover-drake run diagrams/handover_take.yaml
# A person brings the box and lets go once the robots hold it; the robots carry it to the
# desired location (here the hand-over zone, task.present_position), a second person pushes it
# on the way (Fig. 4 d-f: 30 N for 0.3 s), and there the robots present it until a third person
# takes it (Fig. 4 g-h): the taker reaches the box, grips it, hesitates, and pulls it away.  The
# robots see only motion capture (the box's markers and the taker's hand markers): they let go
# when the box leaves the pose they hold, confidently and towards the taker, with the taker's
# hand at it (handover_drake/handover/take_detector.py), and go home once the criterion
# confirms that contact is broken.
duration: 15.0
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
  start_position: [1.1, 0.05, 0.35]
  approach_duration: 3.0
  push_force: [0.0, 30.0, 0.0]   # N: a push during the carry (Fig. 4 d-f), 1 s after the let-go
  push_duration: 0.3
task:
  finish: present               # hold the box at present_position until a person takes it
  present_position: [0.55, 0.0, 0.45]
  opening_duration: 0.5         # s: after a take the paddles clear the box faster (default 1 s)
taker:
  action: take                  # take | grip_and_let_go | push
  start_position: [1.0, -0.25, 0.3]
  start_delay: 1.0              # s after the robots begin presenting
  reach_duration: 1.2
  hesitation: 0.3               # s with the grip on before the pull
  pull_direction: [1.0, 0.0, 0.3]
  pull_distance: 0.3
  pull_duration: 1.0            # peak 0.56 m/s
take:
  mode: exact                   # the window's sum of squares against the noncentral chi-square law
  window_size: 8                # 33 ms at 240 Hz
  displacement: 0.003           # m: the box has left the held pose (delta of the departure)
  hand_markers: true            # the taker's hand wears markers
  detector:
    confidence: 0.99
    take_direction: [1.0, 0.0, 1.0]   # towards the taker's side and up (a pull or a hoist)
    cone_deg: 70.0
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
