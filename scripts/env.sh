# Source this file (bash) to use the project: the venv, its ROS 2 libraries and the colcon
# workspace overlay. `source scripts/env.sh --venv-only` skips the overlay (used while it
# is being built).
_simxr_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_simxr_venv="${SIMXR_VENV:-$_simxr_root/.venv}"
if [ "${SIMXR_SKIP_VENV_ROS:-0}" != 1 ]; then
  # shellcheck source=/dev/null
  source "$_simxr_venv/bin/activate"
  # The wheels' .pth re-executes every interpreter with the ROS library path; set it here
  # once, so that cmake, the linker and child processes see the same path.
  LD_LIBRARY_PATH="$(python -c 'import ros_wheels_bootstrapper as b; print(b.get_ros_paths())')"
  export LD_LIBRARY_PATH
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
  export AMENT_PREFIX_PATH="$_simxr_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$_simxr_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  export ROS_DISTRO=jazzy ROS_VERSION=2 ROS_PYTHON_VERSION=3
fi
if [ "${1:-}" != --venv-only ] && [ -f "$_simxr_root/ros_ws/install/setup.bash" ]; then
  # colcon's setup scripts read unset variables; relax nounset while sourcing.
  _simxr_nounset="$(set +o | grep nounset)"; set +u
  # shellcheck source=/dev/null
  source "$_simxr_root/ros_ws/install/setup.bash"
  eval "$_simxr_nounset"
  # The simxr command line (ROS installs node executables under lib/<package>/).
  export PATH="$_simxr_root/ros_ws/install/simxr_bringup/lib/simxr_bringup:$PATH"
fi
# Offscreen rendering without a display: EGL with Mesa (see README, "Rendering").
export MUJOCO_GL="${MUJOCO_GL:-egl}"
unset _simxr_root _simxr_venv _simxr_nounset
