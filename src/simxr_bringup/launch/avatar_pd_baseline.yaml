# The avatar in real time, driven by the PD-only baseline along a procedural walk:
#   simxr launch avatar_pd_baseline
# Parameter files are looked up in each package's share/<package>/config/.
nodes:
  - name: sim_node
    package: simxr_sim
    executable: sim_node
    parameters: [sim.yaml]
    arguments: []
  - name: pd_baseline
    package: simxr_policy
    executable: pd_baseline_node
    parameters: [pd_baseline.yaml]
