# Example parameters of the bag_player node (defaults are those of `ros2 bag play`).
# Run: ros2 run simxr_sensors bag_player --ros-args --params-file bag_player.yaml
bag_player:
  ros__parameters:
    uri: ''                      # bag directory (with metadata.yaml) or a .mcap/.db3 file
    rate: 1.0                    # rate factor on the recorded timing; settable at runtime
    start_offset: 0.0            # s of bag time skipped from the bag's start
    playback_duration: -1.0      # s of bag time played from the start point; < 0: all
    playback_until_sec: -1.0     # stop at this bag time (s since the epoch); < 0: no limit
    loop: false                  # start over at the end; ~/loop gets a Header (frame 'loop')
    # topics: ['/camera/image']  # topics to play; unset: all
    regex: ''                    # play only topics matching this regex
    exclude_regex: ''            # do not play topics matching this regex
    # exclude_topics: ['/rosout']
    # remap: ['/camera/image:=/replay/image']
    clock: 0.0                   # /clock frequency in Hz (ros2 bag play --clock: 40); 0: off
    start_paused: false
    read_ahead_queue_size: 1000
    delay: 0.0                   # wall s before playback starts
    lockstep: false              # publish on consumer credits instead of recorded timing
    lockstep_ack_topic: '~/ack'  # each message on it grants one credit
    lockstep_ack_type: 'std_msgs/msg/Empty'
    lockstep_pace_topic: ''      # one credit per message on this topic (a frame); '': per msg
    wait_for_acked_timeout: 1.0  # s to wait at the end for reliable subscribers
