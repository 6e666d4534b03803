# The take-away's robustness matrix (paper Fig. 4 g-h): handover-drake robustness diagrams/take_robustness.yaml
# Every condition is the whole experiment (diagrams/handover_take.yaml: brought, held, carried
# through a 30 N push, presented) with its own taker.  A take succeeds when the taker ends with
# the box, nothing fell and nothing was released without the taker's grip; a taker who only
# grips and lets go, or pushes, must not get the box.
scenario: handover_take.yaml
conditions:
  - name: take
  - name: take_fast_pull_0.5s
    overrides: {taker: {pull_duration: 0.5}}
  - name: take_slow_pull_2s
    overrides: {taker: {pull_duration: 2.0}}
  - name: take_long_hesitation_1s
    overrides: {taker: {hesitation: 1.0}}
  - name: take_upwards
    overrides: {taker: {pull_direction: [0.5, 0.0, 1.0]}}
  - name: take_to_the_side
    overrides: {taker: {pull_direction: [1.0, 0.6, 0.2]}}
  - name: take_without_hand_markers
    overrides: {take: {hand_markers: false}}
  - name: grip_and_let_go
    overrides: {taker: {action: grip_and_let_go}}
  - name: push_sideways_30N
    overrides: {taker: {action: push, push_force: [0.0, 30.0, 0.0]}}
  - name: push_down_40N
    overrides: {taker: {action: push, push_force: [0.0, 0.0, -40.0]}}
  - name: push_towards_the_robots_40N
    overrides: {taker: {action: push, push_force: [-40.0, 0.0, 0.0]}}
