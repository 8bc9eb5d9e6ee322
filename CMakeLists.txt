# simfilter: similarity-based point-cloud denoising (Digne 2012), OpenCL + CPU reference.
cmake_minimum_required(VERSION 3.16)
project(simfilter VERSION 0.1.0 LANGUAGES CXX)

option(SIMFILTER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SIMFILTER_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(SIMFILTER_BENCH_PEERS "Build peer comparisons (CGAL) in bench/" OFF)
option(SIMFILTER_WITH_OPENCL "Build the OpenCL backend" ON)
option(SIMFILTER_SANITIZE "Build everything with AddressSanitizer and UBSan (for checking)" OFF)
set(SIMFILTER_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of real clouds used by tests and benchmarks (skipped where absent)")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
if(SIMFILTER_WITH_OPENCL)
  find_package(OpenCL REQUIRED)
endif()

set(SIMFILTER_WARNINGS -Wall -Wextra -Wpedantic -Wshadow)
if(SIMFILTER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- library -------------------------------------------------------------
# Sources are globbed per folder so that each part of the host owns its files.
file(GLOB SIMFILTER_LIB_SOURCES CONFIGURE_DEPENDS
     host/common/*.cpp host/io/*.cpp host/octree/*.cpp host/reference/*.cpp
     host/pipeline/*.cpp)
if(SIMFILTER_WITH_OPENCL)
  file(GLOB SIMFILTER_CL_SOURCES CONFIGURE_DEPENDS host/opencl/*.cpp)
  list(APPEND SIMFILTER_LIB_SOURCES ${SIMFILTER_CL_SOURCES})
  include(cmake/EmbedKernels.cmake OPTIONAL)
endif()

add_library(simfilter ${SIMFILTER_LIB_SOURCES})
add_library(simfilter::simfilter ALIAS simfilter)
target_include_directories(simfilter
  PUBLIC  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/host ${CMAKE_CURRENT_SOURCE_DIR}/kernels
          ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(simfilter PUBLIC Threads::Threads PRIVATE Eigen3::Eigen)
target_compile_options(simfilter PRIVATE ${SIMFILTER_WARNINGS})
target_compile_definitions(simfilter PUBLIC SIMFILTER_VERSION="${PROJECT_VERSION}")
if(SIMFILTER_WITH_OPENCL)
  target_link_libraries(simfilter PRIVATE OpenCL::OpenCL)
  target_compile_definitions(simfilter PUBLIC SIMFILTER_HAVE_OPENCL=1
                             PRIVATE CL_TARGET_OPENCL_VERSION=120)
  if(COMMAND simfilter_embed_kernels)
    simfilter_embed_kernels(simfilter)
  endif()
endif()

# ---- command line ----------------------------------------------------------
file(GLOB SIMFILTER_CLI_SOURCES CONFIGURE_DEPENDS host/cli/*.cpp)
add_executable(simfilter_cli ${SIMFILTER_CLI_SOURCES})
set_target_properties(simfilter_cli PROPERTIES OUTPUT_NAME simfilter)
target_include_directories(simfilter_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/host)
target_link_libraries(simfilter_cli PRIVATE simfilter CLI11::CLI11)
target_compile_options(simfilter_cli PRIVATE ${SIMFILTER_WARNINGS})

install(TARGETS simfilter simfilter_cli EXPORT simfilterTargets
        ARCHIVE DESTINATION lib LIBRARY DESTINATION lib RUNTIME DESTINATION bin)
install(DIRECTORY include/simfilter DESTINATION include)
install(EXPORT simfilterTargets NAMESPACE simfilter:: DESTINATION lib/cmake/simfilter)

# ---- tests and benchmarks -------------------------------------------------------
if(SIMFILTER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SIMFILTER_BUILD_BENCH)
  add_subdirectory(bench)
endif()
