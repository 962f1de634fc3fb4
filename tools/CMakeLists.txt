# tools: the host command line `facecap`.
add_executable(facecap facecap/main.cpp)
target_link_libraries(facecap PRIVATE facecap::tracker CLI11::CLI11)
facecap_warnings(facecap)
