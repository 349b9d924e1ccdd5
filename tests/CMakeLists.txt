include(GoogleTest)

add_library(discern_testing INTERFACE)
target_include_directories(discern_testing INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(discern_testing INTERFACE GTest::gmock absl::status absl::statusor)
add_library(discern::testing ALIAS discern_testing)

# A real PostgreSQL server for a test (tests/testing/postgres_server.h): initdb + pg_ctl from Debian's
# postgresql package, in a temporary directory, as an unprivileged user.
add_library(discern_testing_postgres STATIC testing/postgres_server.cc testing/postgres_server.h)
target_include_directories(discern_testing_postgres PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(discern_testing_postgres PUBLIC absl::status absl::statusor absl::strings
                      PRIVATE PkgConfig::LIBPQ)
add_library(discern::testing_postgres ALIAS discern_testing_postgres)

discern_cc_test(NAME common_test
  SRCS core/common/camera_intrinsics_test.cc core/common/exact_quotient_test.cc core/common/memory_test.cc
    core/common/parallel_test.cc core/common/rgbd_frame_test.cc
  DEPS discern::common)

discern_cc_test(NAME geometry_test
  SRCS core/geometry/range_projection_test.cc core/geometry/zbuffer_test.cc core/geometry/upsample_test.cc
  DEPS discern::geometry)

# Module test directories add themselves as they appear.
foreach(module io synth eval segmentation regionlets scoring structure planes objects recognition store pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/core/${module}/CMakeLists.txt)
    add_subdirectory(core/${module})
  endif()
endforeach()
foreach(dir server client deploy bench fuzz hardening docs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
