cmake_minimum_required(VERSION 3.22)
project(lamem VERSION 0.1.0 LANGUAGES C CXX)

# Release with native codegen by default: the engine relies on AVX-512.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_C_FLAGS_RELEASE "-O3 -DNDEBUG")
option(LAMEM_NATIVE "Compile with -march=native" ON)
if(LAMEM_NATIVE)
  add_compile_options(-march=native)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Protobuf REQUIRED)
find_package(spdlog REQUIRED)
find_package(GTest REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(dnnl QUIET)

enable_testing()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
include(cmake/LamemIdl.cmake)

add_subdirectory(tests)   # first: defines lamem_add_test() used by every module's test/ folder
add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(services)
add_subdirectory(lamem)     # the model library (lamem/model.h)
add_subdirectory(examples)  # the README's embedding example
add_subdirectory(tools)
add_subdirectory(bench)
add_subdirectory(training)  # Python smoke test; needs the lamem-sim target
lamem_add_integration_tests()

# The model library is the engine without DDS (lamem/model.h).
include(cmake/LamemLinkCheck.cmake)
lamem_assert_links_none(lamem_model lamem_transport lamem_service lamem_idl_fastdds lamem_idl_cyclone
  fastrtps fastcdr CycloneDDS::ddsc)
