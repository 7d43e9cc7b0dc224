<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile for RGB-D streams between processes on one host: a shared-memory segment large enough for
     640x480 images (the default 0.5 MB segment sends them as UDP fragments, which stall reliable topics for about a
     second whenever one is lost). UDP stays for discovery and other hosts. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>cleanbot_shm</transport_id>
      <type>SHM</type>
      <segment_size>33554432</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>cleanbot_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="cleanbot_large_data" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>cleanbot_shm</transport_id>
        <transport_id>cleanbot_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
