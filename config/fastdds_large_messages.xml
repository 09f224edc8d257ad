<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for large messages (height grids, point clouds of several MB).
  Use: export FASTRTPS_DEFAULT_PROFILES_FILE=<share>/water_sim/config/fastdds_large_messages.xml
  (publisher and subscribers). A 64 MB shared-memory segment carries multi-MB samples between processes
  on one host; UDPv4 stays for everything else (other hosts, discovery). Built-in transports are off so
  only these two are used. Measured: 4 MB at 30 Hz with no loss, 16 MB at 34-51 msg/s
  (docs/performance.md, section Large messages).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>water_sim_shm</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>water_sim_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="water_sim_large_messages" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>water_sim_shm</transport_id>
          <transport_id>water_sim_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
