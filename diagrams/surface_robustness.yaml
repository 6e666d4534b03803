# The surface-contact matrix (paper Fig. 1): each condition overrides diagrams/surface_contact.yaml.
#   handover-drake robustness diagrams/surface_robustness.yaml [--seeds 10] [--json]
# Columns: make delay p50 / p95 and break delay p95 after Drake's true touch and leave, the peak
# impact force (and over the commanded 15 N), runs with a false contact, the success rate.
scenario: surface_contact.yaml
conditions:
  - name: nominal                 # 5 cm/s, 2 mm noise, a level table, known pose
  - name: approach_2cm_per_s
    overrides: {task: {approach_speed: 0.02}}
  - name: approach_10cm_per_s
    overrides: {task: {approach_speed: 0.10}}
  - name: approach_20cm_per_s
    overrides: {task: {approach_speed: 0.20}}
  - name: noise_1mm
    overrides: {mocap: {noise_std: 0.001}}
  - name: noise_4mm
    overrides: {mocap: {noise_std: 0.004}}
  # The table rolled about its x axis (the box with it, resting on it).
  - name: tilt_+10deg
    overrides: {scene: {table_pose: {rpy: [0.1745, 0.0, 0.0]}, box_pose: {xyz: [0.55, -0.0217, 0.1231], rpy: [0.1745, 0.0, 0.0]}}}
  - name: tilt_-10deg
    overrides: {scene: {table_pose: {rpy: [-0.1745, 0.0, 0.0]}, box_pose: {xyz: [0.55, 0.0217, 0.1231], rpy: [-0.1745, 0.0, 0.0]}}}
  - name: believed_5mm_high
    overrides: {mocap: {surface_error: 0.005}}
  - name: believed_5mm_low
    overrides: {mocap: {surface_error: -0.005}}
  - name: surface_measured
    overrides: {mocap: {surface_pose: measured}}
  - name: bursts_at_touch_and_lift
    overrides: {mocap: {forced_dropouts: [[3.5, 3.7], [6.35, 6.5]]}}
  - name: threshold_rule          # the paper's eq. (2) as the baseline
    overrides: {selector: !ThresholdSelector {}}
