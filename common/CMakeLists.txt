# common: vocabulary types every part of facecap may use (header only, no dependencies).
add_library(facecap_common INTERFACE)
add_library(facecap::common ALIAS facecap_common)
target_include_directories(facecap_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
