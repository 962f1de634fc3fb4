# session: crash-safe session recording, start-up recovery, latency statistics and the session state
# machine of facecapd. Plain structs only: no dependency on tracker/ or hal/.
add_library(facecap_session
  src/files.cpp
  src/yaml_lite.cpp
  src/rows_file.cpp
  src/session_files.cpp
  src/session_id.cpp
  src/latency.cpp
  src/recorder.cpp
  src/recovery.cpp
  src/state_machine.cpp
  src/catalog.cpp
)
add_library(facecap::session ALIAS facecap_session)
target_include_directories(facecap_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(facecap_session PUBLIC facecap::common)
facecap_warnings(facecap_session)
