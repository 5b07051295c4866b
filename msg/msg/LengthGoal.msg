# A ~/deploy_to goal as the node handed it to the solver core: recorded (on
# the topic beside the speed command's, e.g. /boom/length_goal) at the step
# boundary where it took effect, so that `boomsim replay --check` re-runs a
# goal-driven run bit for bit. SI units (REP 103).
float64 target_length   # [m]
float64 max_speed       # [m/s] as the goal asked (0: deployment.max_speed)
