# The avatar driven by the shipped motion imitator along a procedural walk (lockstep):
#   simxr launch avatar_imitator
# Parameter files are looked up in each package's share/<package>/config/.
nodes:
  - name: sim_node
    package: simxr_sim
    executable: sim_node
    parameters: [sim.yaml]
    arguments: []
  - name: imitator
    package: simxr_policy
    executable: imitator_node
    parameters: [imitator_node.yaml]
