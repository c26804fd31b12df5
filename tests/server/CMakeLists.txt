# The runner end to end: the shipped scenes, and bad scene files.
sb_add_test(test_scenes test_scenes.cpp)
target_link_libraries(test_scenes PRIVATE softbreak_scene nlohmann_json::nlohmann_json)
target_compile_definitions(test_scenes PRIVATE SB_SERVER_BIN="$<TARGET_FILE:softbreak-server>")
add_dependencies(test_scenes softbreak-server)

# Every field of every LCM type, encoded in C, decoded in C and in Python (the generated classes
# need only python3's struct module).
find_program(SB_PYTHON3 python3 REQUIRED)
sb_add_test(test_lcm_types test_lcm_types.cpp)
target_link_libraries(test_lcm_types PRIVATE softbreak_lcmtypes nlohmann_json::nlohmann_json)
target_compile_definitions(test_lcm_types PRIVATE SB_PYTHON3="${SB_PYTHON3}"
                           SB_LCM_PYTHON="${PROJECT_BINARY_DIR}/lcmtypes/python")
add_dependencies(test_lcm_types softbreak_lcmtypes_python)

# The real-time server: its parts, in-process over memq://, the tcpq hub, the server
# and hub as processes over tcpq on loopback, replay determinism, and the Python client.
# Each test starts and stops what it needs (free ports, by PID) and is bounded in time.
# The loop rate of these tests: 1 kHz, or 250 Hz under the sanitizers, whose instrumented step
# takes about half of a 1 ms tick (see tests/server/rt_support.hpp).
if(SOFTBREAK_SANITIZE)
  set(sb_test_rate 250)
else()
  set(sb_test_rate 1000)
endif()
find_program(LCM_LOGGER lcm-logger)
find_program(LCM_LOGPLAYER lcm-logplayer)
foreach(t test_rt_units test_rt_memq test_hub test_rt_tcpq test_replay)
  sb_add_test(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE softbreak_realtime nlohmann_json::nlohmann_json)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/server)
  target_compile_definitions(${t} PRIVATE
    SB_SERVER_BIN="$<TARGET_FILE:softbreak-server>"
    SB_HUB_BIN="$<TARGET_FILE:softbreak-hub>"
    SB_PRESS_BIN="$<TARGET_FILE:softbreak-press>"
    SB_LCM_LOGGER="${LCM_LOGGER}" SB_LCM_LOGPLAYER="${LCM_LOGPLAYER}"
    SB_TEST_RATE=${sb_test_rate})
  add_dependencies(${t} softbreak-server softbreak-hub softbreak-press)
  # Alone (ctest -j): a loop keeping its deadlines must not share the 2 cores with other tests.
  set_tests_properties(${t} PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE
    ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
endforeach()

# The Python client (PyPI lcm, in a venv the test makes when it is missing; skipped when it
# cannot be made).
add_test(NAME test_python_client
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_python_test.sh ${PROJECT_BINARY_DIR}/venv
          ${PROJECT_SOURCE_DIR}/server/clients/make_venv.sh ${CMAKE_CURRENT_SOURCE_DIR}/test_python.py
          $<TARGET_FILE:softbreak-hub> $<TARGET_FILE:softbreak-server>
          ${PROJECT_SOURCE_DIR}/server/scenes/paper-sphere.json
          ${PROJECT_SOURCE_DIR}/server/clients/press.py ${PROJECT_BINARY_DIR}/lcmtypes/python
          ${sb_test_rate})
set_tests_properties(test_python_client PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77
  RUN_SERIAL TRUE
  ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")

# Real-time mode with --dump (the renderer draws on its own thread from copies of the state).
if(SOFTBREAK_BUILD_RENDER)
  add_test(NAME test_rt_dump COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_rt_dump.sh
                                     $<TARGET_FILE:softbreak-server>
                                     ${PROJECT_SOURCE_DIR}/server/scenes/paper-sphere.json)
  # The server holds both LCM's and Mesa's allocations until exit: one suppression file for both.
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp sb_supp_lcm)
  file(READ ${PROJECT_SOURCE_DIR}/tests/render/lsan_mesa.supp sb_supp_mesa)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/lsan_rt_dump.supp "${sb_supp_lcm}\n${sb_supp_mesa}")
  set_tests_properties(test_rt_dump PROPERTIES TIMEOUT 60 RUN_SERIAL TRUE
    ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_BINARY_DIR}/lsan_rt_dump.supp")
endif()

# Multirate rendering on virtual time: the contact stiffness query, the blend of body-step
# models, the schedule against full-rate stepping (no threads, so not serial).
sb_add_test(test_multirate test_multirate.cpp)
target_link_libraries(test_multirate PRIVATE softbreak_realtime)
target_include_directories(test_multirate PRIVATE ${PROJECT_SOURCE_DIR}/server)
