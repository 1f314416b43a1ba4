<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile of the predictor, whatever its camera QoS: the launch file and `ros2 run`
     both use it (dtwm_ros/dds_profile.py; DTWM_DDS_PROFILE= for Fast DDS's defaults). With the
     reliable default, stock settings lost ~40 % of a 30 Hz replay's frames from 3 to 8 minutes
     in, and none with this (tools/reliable_camera_replay.py); best effort, below.

     Why: a 640x480 rgb8 frame is 921,600 bytes. Over Fast DDS's default shared-memory
     transport the publisher's segment is 512 KB, smaller than one frame, and over UDP the
     socket receive buffer is the system default (212,992 bytes on Linux): with best effort a
     frame any of whose fragments is lost is dropped, and a window needs 13 consecutive frames.
     Measured (tools/best_effort_camera.py: two processes, 150 frames at 30 Hz, best effort
     both sides): stock settings 63 and 68 frames arrive; this profile on the subscriber only,
     149 and 148 (README, "Cameras").

     What: the predictor's participant uses UDPv4 only (a stock publisher then sends it UDP,
     whatever its own segment size) with 4 MiB socket buffers. The kernel caps the buffer at
     net.core.rmem_max: raise it (sudo sysctl -w net.core.rmem_max=8388608) if that is lower.

     Its writers repair lost fragments within 50 ms: with a subscriber on stock settings (a
     planner, a viewer) the predicted frames arrive over UDP into that subscriber's 212,992-byte
     buffer, a 36-frame burst loses fragments, and the stock 3 s heartbeat period left them
     unrepaired for up to that long (benchmarks/online_latency.py, its listener on stock
     settings: p90 1.551 s, max 3.468; with this, see docs/RELIABILITY.md, session 27). Only
     the repair timing changes, not the QoS the node asks for.

     Its writers and readers free each sample's payload once it leaves the history (DYNAMIC
     history memory) instead of rmw_fastrtps's pool, which keeps every payload it ever held:
     with the pool the node's process grew +0.32 MiB/min [+0.19, +0.46] over a 30-minute soak,
     with this +0.05 [-0.03, +0.13] (docs/RELIABILITY.md, session 28). rmw_fastrtps honours
     the profile's memory policy only with RMW_FASTRTPS_USE_QOS_FROM_XML=1, which the
     predictor sets with this profile (dtwm_ros/dds_profile.py); publishing stays synchronous,
     rmw_fastrtps's own default.

     Use: FASTRTPS_DEFAULT_PROFILES_FILE=<share>/dtwm_ros/config/fastdds_camera.xml (Fast DDS 2,
     Jazzy), which the launch file and the predictor executable set when it is unset; another
     process given it needs RMW_FASTRTPS_USE_QOS_FROM_XML=1 too for the memory policy. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>dtwm_udp_large_buffers</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="dtwm_best_effort_camera" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>dtwm_udp_large_buffers</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="dtwm_writers" is_default_profile="true">
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    <qos>
      <publishMode>
        <kind>SYNCHRONOUS</kind>
      </publishMode>
    </qos>
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
  <data_reader profile_name="dtwm_readers" is_default_profile="true">
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
  </data_reader>
</profiles>
