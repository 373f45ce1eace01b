# Health and bookkeeping of the simulated robot, on /sim/status each control period.

std_msgs/Header header          # stamp: sim time

string mode                     # "lockstep" | "realtime"
string controller               # "external" | "hold": who drives the joints
uint32 episode_id               # bumped by every reset
float64 sim_time                # s since the episode began
uint64 physics_steps            # physics steps since the episode began

bool fallen                     # base too low or tilted, or a non-foot body touches the ground
string fall_reason              # "" | "base_height" | "base_tilt" | "body_contact"

uint8 WATCHDOG_OK = 0
uint8 WATCHDOG_DAMPING = 1      # commands stale: kp = 0, moderate kd
uint8 WATCHDOG_HOLD = 2         # commands stale: PD hold to the default pose
uint8 WATCHDOG_RECOVERING = 3   # commands resumed: ramping back to them
uint8 watchdog_state
float64 command_age             # s (sim time) since the newest accepted command; -1 before the first

uint32 rejected_non_finite      # commands with NaN or infinite values
uint32 rejected_unknown_joint   # commands naming a joint the robot does not have
uint32 rejected_length_mismatch # commands whose arrays disagree in length
uint32 rejected_out_of_range    # commands with negative gains or similar
uint32 clamped_targets          # accepted commands whose targets were clamped to joint limits

uint32 mujoco_warnings          # sum of MuJoCo's warning counters
uint64 control_ticks            # control periods stepped since the node started
uint32 deadline_misses          # realtime mode: ticks that started more than one period late
uint32 lockstep_timeouts        # lockstep mode: ticks stepped on lockstep_timeout, without every awaited command
uint32 late_commands            # commands dropped as answers to an older state (duplicates, out of order)
float64 answer_latency          # wall s from publishing the previous state's /joint_states to reading the
                                # command that completed its answer (every commanded joint; includes the
                                # sim's own publishing of the rest of that state); -1: not answered in full
bool fault                      # non-finite physics state: the sim stopped stepping
string fault_reason
string state_hash                # first 16 hex chars of sha256(qpos, qvel, act, ctrl, time): determinism checks
