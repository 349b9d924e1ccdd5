# Deployment tests (docs/deploy.md). The container test itself (scripts/container_test.sh) is slow and runs as
# its own CI step, not under ctest.

# Debian's python3, which has python3-yaml (scripts/install_deps.sh); a python3 earlier on PATH may not.
find_program(DISCERN_DEPLOY_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT DISCERN_DEPLOY_PYTHON3)
  find_program(DISCERN_DEPLOY_PYTHON3 NAMES python3 REQUIRED)
endif()

if(TARGET discern-server)
  # The manifests parse and agree with the server's default flags, the image's EXPOSE/ENV/VOLUME/USER and the
  # image name the container test builds.
  add_test(NAME deploy_k8s_manifests_agree_with_server
           COMMAND ${DISCERN_DEPLOY_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/k8s_check.py
                   --root ${PROJECT_SOURCE_DIR} --server $<TARGET_FILE:discern-server>)
  # Each of those checks reports its own mistake when one field is broken (so the check above can fail).
  add_test(NAME deploy_k8s_check_catches_mismatches
           COMMAND ${DISCERN_DEPLOY_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/k8s_check.py
                   --root ${PROJECT_SOURCE_DIR} --server $<TARGET_FILE:discern-server> --self-test)
  set_tests_properties(deploy_k8s_manifests_agree_with_server deploy_k8s_check_catches_mismatches
                       PROPERTIES TIMEOUT 60 LABELS deploy)
endif()

if(TARGET discern-server AND TARGET discern-client)
  # docs/deploy.md's local multi-replica recipe, run as written (three servers, --server a,b,c), and the
  # fact the docs state about it: a registration lands in exactly one replica's store.
  add_test(NAME deploy_multi_replica_recipe
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/multi_replica_test.sh
                   $<TARGET_FILE:discern-server> $<TARGET_FILE:discern-client>)
  set_tests_properties(deploy_multi_replica_recipe PROPERTIES TIMEOUT 600 LABELS deploy)
endif()

if(TARGET discern_server_lib AND TARGET discern_synth)
  # The server's maximum connection age (what makes clients re-resolve and spread onto new pods): a real
  # channel is closed after the age and reconnects, an open stream survives it unless a grace is set.
  discern_cc_test(NAME deploy_connection_age_test
    SRCS connection_age_test.cc
    DEPS discern::server_lib discern::synth
    TIMEOUT 120 LABELS deploy)
endif()

if(TARGET discern_server_lib AND TARGET discern_synth AND TARGET discern-server)
  # Replicas that agree: three discern-server processes on one store (a SQLite file; a database on a real
  # PostgreSQL the test starts) see each other's registrations and deletions within a second; and the faults
  # of a PostgreSQL store (database stopped while streaming, SIGKILL during registrations, one label from two
  # replicas at once, a restored older backup).
  discern_cc_test(NAME deploy_replicas_test
    SRCS replicas_test.cc
    DEPS discern::server_lib discern::synth discern::testing_postgres PkgConfig::HTTPLIB
    TIMEOUT 300 LABELS deploy)
  target_compile_definitions(deploy_replicas_test PRIVATE DISCERN_SERVER_BINARY="$<TARGET_FILE:discern-server>")
  add_dependencies(deploy_replicas_test discern-server)
endif()
