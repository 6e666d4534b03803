# The hand-over's robustness matrix (issue 11): handover-drake robustness [diagrams/robustness.yaml]
# Each condition is a name plus overrides of the base scenario, written as in the scenario file;
# `start` places the person's start (box centre) relative to the scene's hand-over zone centre
# (SceneConfig.handover_zone_centre, [0.55, 0, 0.45]): straight-line `distance` [m], `azimuth_deg`
# in the horizontal plane from the robots' front (+x, positive towards +y), and `height` [m]
# above the centre.  The nominal start, [1.1, 0.05, 0.35], is 0.56 m away at about 0 deg and
# height -0.10 m.  Every condition runs the same seeds (--seeds N, from --first-seed).
scenario: handover.yaml
conditions:
  - name: nominal

  # How fast the person brings the box (nominal: 3.0 s).
  - name: approach_1.2s
    overrides: {carrier: {approach_duration: 1.2}}
  - name: approach_1.5s
    overrides: {carrier: {approach_duration: 1.5}}
  - name: approach_2.0s
    overrides: {carrier: {approach_duration: 2.0}}
  - name: approach_4.0s
    overrides: {carrier: {approach_duration: 4.0}}

  # From the side, 0.8 m away (the nominal approach time, so a longer and faster walk).
  - name: start_az-50
    start: {distance: 0.8, azimuth_deg: -50, height: -0.10}
  - name: start_az-25
    start: {distance: 0.8, azimuth_deg: -25, height: -0.10}
  - name: start_az+25
    start: {distance: 0.8, azimuth_deg: 25, height: -0.10}
  - name: start_az+50
    start: {distance: 0.8, azimuth_deg: 50, height: -0.10}
  # The ends of the 0.6-1.0 m range, at the widest angles.
  - name: start_az-50_0.6m
    start: {distance: 0.6, azimuth_deg: -50, height: -0.10}
  - name: start_az+50_0.6m
    start: {distance: 0.6, azimuth_deg: 50, height: -0.10}
  - name: start_az-50_1.0m
    start: {distance: 1.0, azimuth_deg: -50, height: -0.10}
  - name: start_az+50_1.0m
    start: {distance: 1.0, azimuth_deg: 50, height: -0.10}

  # From above and below the hand-over point, and from farther away.
  - name: start_up_0.15
    start: {distance: 0.8, azimuth_deg: 0, height: 0.15}
  - name: start_down_0.15
    start: {distance: 0.8, azimuth_deg: 0, height: -0.15}
  - name: start_far_1.0m
    start: {distance: 1.0, azimuth_deg: 0, height: -0.10}

  # A less steady hand (nominal: 5 mm at 0.4 Hz).
  - name: sway_2cm_0.5Hz
    overrides: {carrier: {sway_amplitude: 0.02, sway_frequency: 0.5}}

  # Motion capture lost in bursts: 1 % of the samples, in bursts of 20-100 ms (on top of the
  # nominal independent and occlusion dropouts).
  - name: mocap_bursts_1pct
    overrides: {mocap: {burst_dropout_fraction: 0.01, burst_duration: [0.02, 0.1]}}

  # Beyond the issue's list: stressors together.  A fast walk from the widest, farthest side
  # start, and an unsteady hand seen through bursty motion capture.
  - name: fast_side_az-50_1.0m
    start: {distance: 1.0, azimuth_deg: -50, height: -0.10}
    overrides: {carrier: {approach_duration: 1.5}}
  - name: fast_side_az-50_1.0m_2.0s
    start: {distance: 1.0, azimuth_deg: -50, height: -0.10}
    overrides: {carrier: {approach_duration: 2.0}}
  - name: sway_and_bursts
    overrides: {carrier: {sway_amplitude: 0.02, sway_frequency: 0.5},
                mocap: {burst_dropout_fraction: 0.01, burst_duration: [0.02, 0.1]}}

  # On the move (issue 23): people hand over a box that is still moving.  The hand's peak speed
  # near the grasp is in each name's comment; at <= 0.15 m/s the robots must take the box (95 %),
  # faster they may give up (task.approach_timeout), but never drop it or close on nothing.
  # Sway in all three axes (sway_axes: x at 1.3 f, y at f, z at 0.7 f), peak ~1.2 A 2 pi f.
  - name: sway_1cm_0.4Hz        # 0.03 m/s
    overrides: {carrier: {sway_amplitude: 0.01, sway_frequency: 0.4, sway_axes: [0.7, 0.7, 0.5]}}
  - name: sway_1cm_0.8Hz        # 0.06 m/s
    overrides: {carrier: {sway_amplitude: 0.01, sway_frequency: 0.8, sway_axes: [0.7, 0.7, 0.5]}}
  - name: sway_1cm_1.2Hz        # 0.09 m/s
    overrides: {carrier: {sway_amplitude: 0.01, sway_frequency: 1.2, sway_axes: [0.7, 0.7, 0.5]}}
  - name: sway_2.5cm_0.4Hz      # 0.08 m/s
    overrides: {carrier: {sway_amplitude: 0.025, sway_frequency: 0.4, sway_axes: [0.7, 0.7, 0.5]}}
  - name: sway_2.5cm_0.8Hz      # 0.15 m/s
    overrides: {carrier: {sway_amplitude: 0.025, sway_frequency: 0.8, sway_axes: [0.7, 0.7, 0.5]}}
  - name: sway_2.5cm_1.2Hz      # 0.23 m/s
    overrides: {carrier: {sway_amplitude: 0.025, sway_frequency: 1.2, sway_axes: [0.7, 0.7, 0.5]}}
  - name: sway_4cm_0.4Hz        # 0.12 m/s
    overrides: {carrier: {sway_amplitude: 0.04, sway_frequency: 0.4, sway_axes: [0.7, 0.7, 0.5]}}
  - name: sway_4cm_0.8Hz        # 0.24 m/s
    overrides: {carrier: {sway_amplitude: 0.04, sway_frequency: 0.8, sway_axes: [0.7, 0.7, 0.5]}}
  - name: sway_4cm_1.2Hz        # 0.36 m/s
    overrides: {carrier: {sway_amplitude: 0.04, sway_frequency: 1.2, sway_axes: [0.7, 0.7, 0.5]}}
  # A hand that never stops: it passes the hand-over point at this velocity and drifts on
  # (along x: on towards the robots; along y: across the zone).
  - name: drift_x_5cm_per_s
    overrides: {carrier: {drift_velocity: [-0.05, 0.0, 0.0]}}
  - name: drift_x_10cm_per_s
    overrides: {carrier: {drift_velocity: [-0.10, 0.0, 0.0]}}
  - name: drift_x_15cm_per_s
    overrides: {carrier: {drift_velocity: [-0.15, 0.0, 0.0]}}
  - name: drift_y_5cm_per_s
    overrides: {carrier: {drift_velocity: [0.0, 0.05, 0.0]}}
  - name: drift_y_10cm_per_s
    overrides: {carrier: {drift_velocity: [0.0, 0.10, 0.0]}}
  - name: drift_y_15cm_per_s
    overrides: {carrier: {drift_velocity: [0.0, 0.15, 0.0]}}
  # Stop and go: the person stops 11 cm short (in reach) for a second, then comes on.
  - name: stop_and_go
    overrides: {carrier: {pause_fraction: 0.8, pause_duration: 1.0}}
  # The real KTH giver (diagrams/givers/kth_baton.csv, 0.16 m/s at the grip), slower and faster.
  - name: kth_baton_x0.7
    overrides: {carrier: {sway_amplitude: 0.0, path: {file: givers/kth_baton.csv, time_scale: 0.7}}}
  - name: kth_baton_x1.0
    overrides: {carrier: {sway_amplitude: 0.0, path: {file: givers/kth_baton.csv, time_scale: 1.0}}}
  - name: kth_baton_x1.5
    overrides: {carrier: {sway_amplitude: 0.0, path: {file: givers/kth_baton.csv, time_scale: 1.5}}}
  # All of it at once: a swaying, drifting hand seen through bursty motion capture.
  - name: sway_drift_bursts
    overrides: {carrier: {sway_amplitude: 0.025, sway_frequency: 0.8, sway_axes: [0.7, 0.7, 0.5],
                          drift_velocity: [0.0, 0.05, 0.0]},
                mocap: {burst_dropout_fraction: 0.01, burst_duration: [0.02, 0.1]}}

  # The take-away (paper Fig. 4 g-h): the whole experiment (diagrams/handover_take.yaml: brought,
  # held, carried through a 30 N push, presented) with its own taker.  A take succeeds when the
  # taker ends with the box, nothing fell and nothing was released without the taker's grip; a
  # taker who only grips and lets go, or pushes, must not get the box.  Peak speeds are
  # 1.875 x pull_distance (0.3 m) / pull_duration.
  - name: take
    scenario: handover_take.yaml
  - name: take_hoist_0.3mps
    scenario: handover_take.yaml
    overrides: {taker: {pull_direction: [0.0, 0.0, 1.0], pull_duration: 1.875}}
  - name: take_hoist_0.6mps
    scenario: handover_take.yaml
    overrides: {taker: {pull_direction: [0.0, 0.0, 1.0], pull_duration: 0.94}}
  - name: take_hoist_1.0mps
    scenario: handover_take.yaml
    overrides: {taker: {pull_direction: [0.0, 0.0, 1.0], pull_duration: 0.5625}}
  - name: take_pull_0.3mps
    scenario: handover_take.yaml
    overrides: {taker: {pull_direction: [1.0, 0.0, 0.0], pull_duration: 1.875}}
  - name: take_pull_0.6mps
    scenario: handover_take.yaml
    overrides: {taker: {pull_direction: [1.0, 0.0, 0.0], pull_duration: 0.94}}
  - name: take_pull_1.0mps
    scenario: handover_take.yaml
    overrides: {taker: {pull_direction: [1.0, 0.0, 0.0], pull_duration: 0.5625}}
  - name: take_sideways
    scenario: handover_take.yaml
    overrides: {taker: {pull_direction: [1.0, 0.6, 0.0]}}
  - name: take_diagonal
    scenario: handover_take.yaml
    overrides: {taker: {pull_direction: [1.0, -0.5, 1.0]}}
  - name: take_hold_0.5s_first
    scenario: handover_take.yaml
    overrides: {taker: {hesitation: 0.5}}
  - name: take_mocap_bursts
    scenario: handover_take.yaml
    overrides: {mocap: {burst_dropout_fraction: 0.01, burst_duration: [0.02, 0.1]}}
  - name: take_without_hand_markers
    scenario: handover_take.yaml
    overrides: {take: {hand_markers: false}}
  # The real KTH take (diagrams/givers/kth_take.csv: the baton after the taker's grip, 0.6 m/s
  # peak), turned to head along the pull direction.
  - name: take_recorded_kth
    scenario: handover_take.yaml
    overrides: {taker: {path: {file: givers/kth_take.csv}, pull_direction: [1.0, 0.0, 0.0]}}
  - name: grip_and_let_go
    scenario: handover_take.yaml
    overrides: {taker: {action: grip_and_let_go}}
  - name: push_sideways_40N
    scenario: handover_take.yaml
    overrides: {taker: {action: push, push_force: [0.0, 40.0, 0.0]}}
  - name: push_down_40N
    scenario: handover_take.yaml
    overrides: {taker: {action: push, push_force: [0.0, 0.0, -40.0]}}
  - name: push_towards_the_robots_40N
    scenario: handover_take.yaml
    overrides: {taker: {action: push, push_force: [-40.0, 0.0, 0.0]}}
