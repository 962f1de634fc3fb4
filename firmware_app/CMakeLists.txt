# firmware_app: facecapd, the capture-unit daemon that wires tracker, hal and board together.
add_subdirectory(downstream)
add_subdirectory(session)
