# CMocka tests through CTest, one file per lib/ concern (tests/<concern>/test_*.c|cpp).
find_package(cmocka REQUIRED CONFIG)

# sb_add_test(NAME source...): a CMocka test linked with the static core; it may include the
# library's internal headers (lib/) to test kernels alone.
function(sb_add_test name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/tests
                                             ${CMOCKA_INCLUDE_DIR})
  target_link_libraries(${name} PRIVATE softbreak_static softbreak_warnings Eigen3::Eigen
                                        ${CMOCKA_LIBRARIES} m)
  set_target_properties(${name} PROPERTIES C_EXTENSIONS OFF)
  target_compile_definitions(${name} PRIVATE
    SB_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    SB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 600)
endfunction()

# The folders of lib/ include only folders below them (README: how the library is laid out).
add_test(NAME test_layers COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_layers.py
                                   ${PROJECT_SOURCE_DIR}/lib)

sb_add_test(test_mesh mesh/test_mesh.cpp)
sb_add_test(test_loaders mesh/test_loaders.cpp)
sb_add_test(test_corpus mesh/test_corpus.cpp)
sb_add_test(test_physics physics/test_physics.cpp)
sb_add_test(test_parallel parallel/test_parallel.cpp)
# The worker pool under ThreadSanitizer: pool.cpp and a driver in an executable of their own
# (TSan cannot be combined with the other sanitizers, so never with softbreak_flags).
include(CheckCXXSourceCompiles)
set(CMAKE_REQUIRED_FLAGS -fsanitize=thread)
set(CMAKE_REQUIRED_LINK_OPTIONS -fsanitize=thread)
check_cxx_source_compiles("int main() { return 0; }" SB_HAVE_TSAN)
unset(CMAKE_REQUIRED_FLAGS)
unset(CMAKE_REQUIRED_LINK_OPTIONS)
if(SB_HAVE_TSAN)
  find_package(Threads REQUIRED)
  add_executable(test_pool_tsan parallel/tsan_pool.cpp ${PROJECT_SOURCE_DIR}/lib/parallel/pool.cpp)
  target_include_directories(test_pool_tsan PRIVATE ${PROJECT_SOURCE_DIR}/lib)
  target_compile_options(test_pool_tsan PRIVATE -fsanitize=thread -O1 -g)
  target_link_options(test_pool_tsan PRIVATE -fsanitize=thread)
  target_link_libraries(test_pool_tsan PRIVATE Threads::Threads)
  add_test(NAME test_pool_tsan COMMAND test_pool_tsan)
  set_tests_properties(test_pool_tsan PROPERTIES TIMEOUT 300
    ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1 exitcode=66")
endif()
sb_add_test(test_sleep physics/test_sleep.cpp)
sb_add_test(test_rest_state physics/test_rest_state.cpp)
sb_add_test(test_material physics/test_material.cpp)
sb_add_test(test_plasticity physics/test_plasticity.cpp)
sb_add_test(test_guard_blocks physics/test_guard_blocks.cpp)
sb_add_test(test_contact contact/test_contact.cpp)
sb_add_test(test_fragment_contact contact/test_fragment_contact.cpp)
sb_add_test(test_fracture fracture/test_fracture.cpp)
sb_add_test(test_cut fracture/test_cut.cpp)
sb_add_test(test_force_continuity fracture/test_force_continuity.c)
sb_add_test(test_capi capi/test_capi.c)
sb_add_test(test_empty_world capi/test_empty_world.c)
# One committed hash of the paper scene, from the static and the shared library alike.
sb_add_test(test_determinism capi/test_determinism.c)
add_executable(test_determinism_shared capi/test_determinism.c)
target_include_directories(test_determinism_shared PRIVATE ${CMOCKA_INCLUDE_DIR})
target_link_libraries(test_determinism_shared PRIVATE softbreak softbreak_warnings
                                                      ${CMOCKA_LIBRARIES})
add_test(NAME test_determinism_shared COMMAND test_determinism_shared)
sb_add_test(test_header_c99 capi/test_header_c99.c)
set_target_properties(test_header_c99 PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_options(test_header_c99 PRIVATE -pedantic-errors)
sb_add_test(test_shapes contact/test_shapes.cpp)
# The OSMesa renderer and the runner's --dump.
if(SOFTBREAK_BUILD_RENDER)
  sb_add_test(test_render render/test_render.cpp)
  target_link_libraries(test_render PRIVATE PkgConfig::PNG)  # the renderer is in softbreak_static
  sb_add_test(test_render_header_c99 render/test_render_header_c99.c)
  set_target_properties(test_render_header_c99 PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(test_render_header_c99 PRIVATE -pedantic-errors)
  if(SOFTBREAK_BUILD_SERVER)
    sb_add_test(test_dump render/test_dump.cpp)
    target_link_libraries(test_dump PRIVATE softbreak_scene)
    target_compile_definitions(test_dump PRIVATE SB_SERVER_BIN="$<TARGET_FILE:softbreak-server>")
    add_dependencies(test_dump softbreak-server)
  endif()
  # Mesa keeps a few allocations until exit; under the sanitizers suppress those (and only
  # those), here and in the softbreak-server that test_dump starts.
  set(sb_render_tests test_render test_render_header_c99)
  if(SOFTBREAK_BUILD_SERVER)
    list(APPEND sb_render_tests test_dump)
  endif()
  set_tests_properties(${sb_render_tests} PROPERTIES ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/render/lsan_mesa.supp")
endif()
if(SOFTBREAK_BUILD_SERVER)
  add_subdirectory(server)
endif()

if(SOFTBREAK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# The fuzz harnesses' seeds and kept crash inputs, run once (a SOFTBREAK_FUZZ build fuzzes them
# instead; the top level adds tests/fuzz then).
if(NOT SOFTBREAK_FUZZ)
  add_subdirectory(fuzz)
endif()

# Install, then build and run the README's embedding example against the installed package.
set(SB_CONSUMER_FLAGS "")
if(SOFTBREAK_SANITIZE)
  set(SB_CONSUMER_FLAGS "-fsanitize=address,undefined")
endif()
add_test(NAME test_install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/test_install.sh
                                   ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} "${SB_CONSUMER_FLAGS}"
                                   $<IF:$<BOOL:${SOFTBREAK_BUILD_RENDER}>,ON,OFF>)
set_tests_properties(test_install PROPERTIES TIMEOUT 300)
# Every C and C++ source formatted as .clang-format says.
find_program(CLANG_FORMAT clang-format)
add_test(NAME test_format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_format.sh
                                  ${PROJECT_SOURCE_DIR} ${CLANG_FORMAT})
# softbreak inside a parent project (add_subdirectory): no tests, benchmarks or -Werror there.
add_test(NAME test_subproject COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/test_subproject.sh
                                      ${PROJECT_SOURCE_DIR})
set_tests_properties(test_subproject PROPERTIES TIMEOUT 600)
sb_add_test(test_stress stress/test_stress.cpp)
