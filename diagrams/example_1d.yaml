# The paper's 1-D example (eqs. 10-11, Fig. 2): handover-drake example-1d
# Swap the transition rule by changing the tag of `selector`, e.g.
#   selector: !ThresholdSelector {}       # the paper's eq. (2)
#   selector: !HysteresisSelector {enter_distance: 0.02, exit_distance: 0.03}
duration: 2.0          # s
period: 0.001          # s; sensors, estimator and selector (the paper gives no sample time)
system_noise_std: 0.007   # sigma (a standard deviation, not a variance)
agent_noise_std: 0.007    # sigma^e
seed: 0
estimator:
  window_size: 30           # T_k
  contact_distance: 0.02    # delta
  mode: chi                 # the paper's reading for d = 1
  spread: standard_error
selector: !ConfidenceSelector
  confidence: 0.99          # delta_p
