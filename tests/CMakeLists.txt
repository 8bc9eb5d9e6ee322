# Tests: one GoogleTest executable per tests/test_*.cpp, registered with CTest.
find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB SIMFILTER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${SIMFILTER_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                             ${PROJECT_SOURCE_DIR}/host ${PROJECT_SOURCE_DIR}/kernels)
  target_link_libraries(${name} PRIVATE simfilter GTest::gtest GTest::gtest_main Eigen3::Eigen)
  target_compile_options(${name} PRIVATE ${SIMFILTER_WARNINGS})
  target_compile_definitions(${name} PRIVATE
    SIMFILTER_TEST_DATA_DIR="${SIMFILTER_DATA_DIR}"
    SIMFILTER_CLI_PATH="$<TARGET_FILE:simfilter_cli>")
  add_dependencies(${name} simfilter_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
