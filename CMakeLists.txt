cmake_minimum_required(VERSION 3.25)
project(discern VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DISCERN_BUILD_TESTS "Build the unit tests and benchmarks" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Every dependency is a Debian 12 package; scripts/install_deps.sh installs them.
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(absl REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d flann calib3d)
# PCL's config otherwise drags in VTK, whose config fails without MPI; nothing here needs VTK.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(PCL 1.12 REQUIRED COMPONENTS common io kdtree search sample_consensus segmentation
                                           surface filters features)

# Intrinsics files (core/io): OpenCV's YAML and XML formats, read without cv::FileStorage (docs/io.md).
find_package(yaml-cpp REQUIRED)
find_package(tinyxml2 REQUIRED)
# JPEG bytes (core/io): decoded with libjpeg itself, whose warnings about corrupt data are errors there.
find_package(JPEG REQUIRED)

# Service-side dependencies (proto/, server/, client/ and the model store); see docs/dependencies.md.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# MCAP chunk decompression (core/io/recording.cc)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
find_package(ZLIB REQUIRED)  # MCAP CRCs
find_package(BZip2 REQUIRED)  # ROS 1 bag chunks
# The PostgreSQL model store (core/store/postgres_model_store.h): libpq from libpq-dev.
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)

include(cmake/discern_helpers.cmake)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

if(DISCERN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(core)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/proto/CMakeLists.txt)
  add_subdirectory(proto)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/client/CMakeLists.txt)
  add_subdirectory(client)
endif()
if(DISCERN_BUILD_TESTS)
  add_subdirectory(tests)
endif()
