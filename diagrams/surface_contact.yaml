# Contact with a surface (paper Fig. 1): the left arm brings its paddle down onto the table from
# free space; the criterion on the pad's signed distance to the table top switches to a force
# controller that presses with 15 N while it wipes 20 cm along the table, then lifts off, and
# the criterion confirms the break.  handover-drake run diagrams/surface_contact.yaml --json
surface: true
duration: 9.0
mocap: {noise_std: 0.002, marker_offset: 0.01, surface_pose: known}
estimator:
  window_size: 8
  contact_distance: 0.003
  mode: exact
  measurement: !PointToPlaneDistance {}
selector: !ConfidenceSelector {confidence: 0.99, release: true}
task: {approach_speed: 0.05, normal_force: 15.0, wipe_length: 0.2, wipe_duration: 2.0}
