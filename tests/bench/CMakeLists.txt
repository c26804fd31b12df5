# Benchmarks: programs that print and save their numbers (CSV); never run as tests.
add_executable(bench_step bench_step.cpp)
target_link_libraries(bench_step PRIVATE softbreak_static softbreak_warnings)
# the awake-fraction sweep picks the pass (core/sleep.hpp), as the tests switch the SIMD pass
target_include_directories(bench_step PRIVATE ${PROJECT_SOURCE_DIR}/lib)
# Fragment contact's cost on the paper press, off against on in the same run, and its stage alone.
add_executable(bench_fragment_contact bench_fragment_contact.cpp)
target_link_libraries(bench_fragment_contact PRIVATE softbreak_static softbreak_warnings)
target_include_directories(bench_fragment_contact PRIVATE ${PROJECT_SOURCE_DIR}/lib)

# Accuracy against cost, stability limits, indentation against Hertz. They use the
# public API only; tests/bench/run_all_charts.sh runs them and draws the charts.
foreach(b bench_accuracy bench_stability bench_indentation)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${b}.cpp)
    add_executable(${b} ${b}.cpp)
    target_link_libraries(${b} PRIVATE softbreak_static softbreak_warnings m)
    target_compile_definitions(${b} PRIVATE SB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endforeach()

# Contact sheets of dumped frames (libpng only) and the renderer's cost.
if(SOFTBREAK_BUILD_RENDER)
  add_executable(contact_sheet contact_sheet.cpp)
  target_link_libraries(contact_sheet PRIVATE PkgConfig::PNG softbreak_warnings)
  # Frames of the paper block cut by sb_world_cut_plane, for make_contact_sheets.sh.
  add_executable(cut_frames cut_frames.cpp)
  target_link_libraries(cut_frames PRIVATE softbreak_static softbreak_warnings m)
  add_executable(blade_frames blade_frames.cpp)
  target_link_libraries(blade_frames PRIVATE softbreak_static softbreak_warnings m)
  if(SOFTBREAK_BUILD_SERVER)  # it times the dumper's capture
    add_executable(bench_render bench_render.cpp)
    target_link_libraries(bench_render PRIVATE softbreak_scene softbreak_warnings)
    target_compile_definitions(bench_render PRIVATE SB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endif()

# The real-time server under a 1 kHz device stream, through softbreak-hub (tcpq) and
# in-process (memq): missed deadlines, jitter, pose-to-force round trip.
#   bench_realtime --seconds 60 --csv bench_realtime.csv
if(SOFTBREAK_BUILD_SERVER)
  add_executable(bench_realtime bench_realtime.cpp)
  target_link_libraries(bench_realtime PRIVATE softbreak_realtime softbreak_warnings)
  target_compile_definitions(bench_realtime PRIVATE SB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SB_HUB_BIN="$<TARGET_FILE:softbreak-hub>" SB_SERVER_BIN="$<TARGET_FILE:softbreak-server>")
  add_dependencies(bench_realtime softbreak-hub softbreak-server)
endif()

# Peers in the same run: the same meshes in Bullet's btSoftBody (Debian libbullet-dev), off by
# default so that a build needs nothing beyond the project's own dependencies.
#   cmake -DSOFTBREAK_BENCH_PEERS=ON ...; bench_peers results/bench_peers.csv
option(SOFTBREAK_BENCH_PEERS "Build bench_peers against Bullet's btSoftBody" OFF)
if(SOFTBREAK_BENCH_PEERS)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
  add_executable(bench_peers bench_peers.cpp)
  target_link_libraries(bench_peers PRIVATE softbreak_static PkgConfig::BULLET m)
endif()

# The multirate scheme's force error against full-rate stepping (virtual time, no threads):
#   bench_multirate --csv results/bench_multirate.csv --trace results/multirate_trace.csv
if(SOFTBREAK_BUILD_SERVER)
  add_executable(bench_multirate bench_multirate.cpp)
  target_link_libraries(bench_multirate PRIVATE softbreak_realtime softbreak_warnings)
  target_include_directories(bench_multirate PRIVATE ${PROJECT_SOURCE_DIR}/server)
  target_compile_definitions(bench_multirate PRIVATE SB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The tool's force tick to tick while the paper's scenes break the block, for each inversion
# guard ramp, and what the worst ticks are made of (reads the world's internals):
#   bench_continuity --csv results/bench_continuity.csv --worst 5
add_executable(bench_continuity bench_continuity.cpp)
target_link_libraries(bench_continuity PRIVATE softbreak_static softbreak_warnings)
target_include_directories(bench_continuity PRIVATE ${PROJECT_SOURCE_DIR}/lib)

# What a cut costs against mesh size (one local cut, a plane through the body):
#   bench_cut tests/bench/bench_cut.csv
add_executable(bench_cut bench_cut.cpp)
target_link_libraries(bench_cut PRIVATE softbreak_static softbreak_warnings)
target_include_directories(bench_cut PRIVATE ${PROJECT_SOURCE_DIR}/lib)
