# A chunk of consecutive rollout steps of one environment, for training (DAgger / PPO).
# Arrays are flattened row-major: observations is steps x observation_dim, and so on.

# stamp: when the chunk was closed (s).
std_msgs/Header header

# Environment and episode the steps belong to; first_tick is the tick of the first step.
uint32 env_id
uint64 episode
uint64 first_tick

# Policy that acted (its actions were applied to the simulator).
string policy

uint32 steps
uint32 observation_dim
uint32 action_dim

# Normalized policy inputs as fed to the network (unitless).
float32[] observations
# Actions of the acting policy (PD-target parametrization of that policy, unitless).
float32[] actions
# Actions of the teacher for the same observations (empty when there is no teacher).
float32[] teacher_actions
# Reward per step (unitless), and episode-end flags per step.
float32[] rewards
bool[] terminated
bool[] truncated
