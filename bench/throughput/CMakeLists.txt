# Throughput benchmark: the read/write timer, and (SIMFILTER_BENCH_PEERS=ON) the CGAL peer.
add_executable(throughput_io ${CMAKE_CURRENT_SOURCE_DIR}/throughput_io.cpp)
target_link_libraries(throughput_io PRIVATE simfilter)
target_compile_options(throughput_io PRIVATE ${SIMFILTER_WARNINGS})

if(SIMFILTER_BENCH_PEERS)
  # Peers only: CGAL (header-only) with Eigen for its SVD and TBB for CGAL::Parallel_tag; never
  # part of the main build.
  find_package(CGAL REQUIRED)
  # TBB only for this peer: without it the quality peers (bench/quality) still build.
  find_package(TBB QUIET)
  if(NOT TBB_FOUND)
    message(STATUS "SIMFILTER_BENCH_PEERS: TBB not found (Debian: libtbb-dev), so the "
                   "throughput peer throughput_cgal_jet is not built")
  else()
    # CGAL adds its module folder to the module path only in the scope that found it first.
    list(APPEND CMAKE_MODULE_PATH ${CGAL_DIR})
    include(CGAL_TBB_support)
    include(CGAL_Eigen3_support)
    add_executable(throughput_cgal_jet ${CMAKE_CURRENT_SOURCE_DIR}/peers/cgal_jet.cpp)
    target_link_libraries(throughput_cgal_jet PRIVATE simfilter CGAL::CGAL CGAL::Eigen3_support
                          CGAL::TBB_support)
  endif()
endif()
