# One online identification of the driver at the wheel (driver_identifier, issue 13):
# the model fitted to the running trial's data up to header.stamp, by the same code path as
# `driver-sim identify` (driver_sim.offline.batch.fit_trial). The last one of a trial
# (final = true) is the fit over the whole trial and equals `driver-sim identify` of its bag.
std_msgs/Header header             # stamp: the end of the data used (trial time)
uint32 trial_index
string model                       # G_I ... G_VIII
uint32 update                      # 0, 1, 2, ... per trial and model
bool final                         # the whole trial, cold-started as offline
string[] parameter_names           # the model's identified parameters (q_y, q_theta, ...)
float64[] values                   # natural units; NaN when the fit failed
float64[] standard_errors          # Gauss-Newton; NaN where not available
float64 delay_s                    # tau' [s]
uint8 noise_nc                     # H' = C/A orders
uint8 noise_na
float64 xi_upsilon_deg             # Xi(upsilon), eq. 4.20 [deg]
float64 xi_eps_deg                 # Xi(epsilon) [deg]
float64 vaf_percent
uint32 samples                     # samples in the cost window
uint32 iterations
string[] flags                     # FIT_FLAGS keys, plus online ones (too_little_data, ...)
string message
float64 compute_s                  # wall time of the fit in the worker [s]
float64 data_start_s               # first sample used (trial time) [s]
uint32 merged_updates              # real time: updates folded into this one (fit too slow)
