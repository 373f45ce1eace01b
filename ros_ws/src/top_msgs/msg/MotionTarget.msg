# The re-timed upper-body target that time_optimizer hands to the controllers each tick.
#
# Published on /top/target at the control rate (50 Hz). The playhead advances in
# source time by control_period * 0.01 / applied_dt per tick, so applied_dt = 0.01 s
# plays at the original speed and applied_dt = 0.05 s five times slower.
# position/velocity are the linear interpolation of the neighbouring source frames,
# with velocity scaled to the executed speed.

std_msgs/Header header          # stamp: the control tick (sim time)

string source_id                # clip being executed
string mode                     # "top" | "fixed" | "no_prior" | "no_chunk"
string[] joint_names            # upper-body joints (same order as position/velocity)
float64[] position              # rad, interpolated target m'_t
float64[] velocity              # rad/s, at the executed speed
float64[6] base_orientation_6d  # interpolated base orientation (6D)
float32[] z                     # latent of the nearest source frame (empty in no_prior mode)
string encoder_id                # the motion encoder that produced z (MotionClip.encoder_id; "" when z is empty or its clip names none)

float64 playhead                # s, source time being executed
float64 applied_dt              # s per source interval applied at this tick, in [0.01, 0.1]
float64[] dt_chunk              # s, the latest prediction for the next N ticks (N = 10; 1 for no_chunk)
float64 slow_factor             # applied_dt / 0.01: 1 = original speed, 5 = five times slower
float64 lag                     # s, how far the playhead is behind the newest frame of a live source (0 for bags)

bool holding                    # true when the playhead is held (starved buffer, stale state, end of motion)
string hold_reason              # "" | "end_of_motion" | "starved" | "stale_state" | "waiting_for_reference"
bool motion_complete            # true once the last frame of the clip has been executed
