# downstream: the parameter packet and its transports (Modbus TCP/RTU client, UDP, Modbus status/control server).
add_library(facecap_downstream
  src/packet.cpp
  src/schema.cpp
  src/sender_thread.cpp
  src/modbus_client.cpp
  src/udp_sender.cpp
  src/control_server.cpp
)
add_library(facecap::downstream ALIAS facecap_downstream)
target_include_directories(facecap_downstream PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Free of face code on purpose: the packet is a plain struct the daemon fills from the tracker's result.
target_link_libraries(facecap_downstream PUBLIC facecap::common Threads::Threads PRIVATE PkgConfig::LIBMODBUS)
facecap_warnings(facecap_downstream)
