# control: facecapd's operator control socket (a Unix-domain line protocol; the simulated board's
# gpio.sim.socket) and its client. No hardware, no faces: the daemon registers the commands.
add_library(facecap_control src/control_socket.cpp)
add_library(facecap::control ALIAS facecap_control)
target_include_directories(facecap_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facecap_control PUBLIC Threads::Threads)
facecap_warnings(facecap_control)
