# bench/quality: peer programs for the quality harness (quality.py); CGAL only with SIMFILTER_BENCH_PEERS.
if(SIMFILTER_BENCH_PEERS)
  find_package(CGAL REQUIRED)
  add_executable(cgal_peers ${CMAKE_CURRENT_SOURCE_DIR}/peers/cgal_peers.cpp)
  # jet fitting needs CGAL's Eigen SVD traits.
  target_link_libraries(cgal_peers PRIVATE CGAL::CGAL Eigen3::Eigen)
  target_compile_definitions(cgal_peers PRIVATE CGAL_EIGEN3_ENABLED)
  set_target_properties(cgal_peers PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench/quality)
endif()
