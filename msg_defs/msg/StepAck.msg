# Progress report of a node to vehicle_dynamics (and the experiment runner).
# Accelerated mode is lock-step: the vehicle advances only while every required node has
# acknowledged the ticks it was sent, so no message is lost and runs are reproducible.
string STATUS_READY = ready            # prepared for trial_index (road received, bag open)
string STATUS_STEP = step              # processed everything up to tick
string STATUS_CLOSED = closed          # the trial's bag is closed (recorder)
string STATUS_ABORTED = aborted        # the subject ended the session (driver_display: Esc, window closed)

std_msgs/Header header
string node_name
uint32 trial_index
uint64 tick
string status
