# Ground truth at one step (/plant/truth): the plant's true states and the true relative
# posture errors (2)-(3) of the followers.
uint64 step
float64 t # simulation time [s]
VehicleTruth[] vehicles # the leader first, in id order
ErrorTruth[] errors # the followers 1..n
