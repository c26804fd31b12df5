# The core library: one concern a folder. Built once as objects, then shared and static.
set(SOFTBREAK_SOURCES
  base/error.cpp
  parallel/pool.cpp
  core/world.cpp
  core/step.cpp
  core/contact_stage.cpp
  core/fragment_stage.cpp
  core/blade_stage.cpp
  state/nodes.cpp
  mesh/box.cpp
  mesh/mesh_data.cpp
  mesh/topology.cpp
  mesh/quality.cpp
  physics/springs.cpp
  physics/guard.cpp
  physics/integrators.cpp
  core/sleep.cpp
  contact/shapes.cpp
  contact/contact.cpp
  contact/fragment_contact.cpp
  fracture/split.cpp
  fracture/cut.cpp
  fracture/fracture.cpp
  query/query.cpp
  query/contact_stiffness.cpp
  capi/capi.cpp
  capi/capi_haptic.cpp
)
# Mesh file loaders (TetGen, Gmsh).
list(APPEND SOFTBREAK_SOURCES mesh/tetgen.cpp mesh/gmsh.cpp)

add_library(softbreak_objects OBJECT ${SOFTBREAK_SOURCES})
set_target_properties(softbreak_objects PROPERTIES POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(softbreak_objects
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(softbreak_objects PRIVATE SOFTBREAK_BUILDING SOFTBREAK_SHARED)
find_package(Threads REQUIRED)
target_link_libraries(softbreak_objects PRIVATE softbreak_warnings Eigen3::Eigen ccd Threads::Threads)
# Results must not depend on the compiler's target (SOFTBREAK_NATIVE's -march=native): besides
# -ffp-contract=off (softbreak_flags, every target), Eigen's explicit vectors are off, because
# their width (SSE2 or AVX) sets the order of its sums (the CG's dot products and norms). The
# AVX2 kernels are chosen at run time and match the scalar loops bit for bit.
# -fno-math-errno: sqrt without the errno branch; results are unchanged (IEEE sqrt either way).
target_compile_options(softbreak_objects PRIVATE -fno-math-errno)
target_compile_definitions(softbreak_objects PRIVATE EIGEN_DONT_VECTORIZE)

# The renderer (softbreak_render.h), optional: it needs OSMesa and libpng. Its objects go into
# both libraries; OSMesa and libpng are private dependencies of the shared one and interface
# dependencies of the static one. Only OSMesa's GL: with libGL linked too, every image comes back
# black with no error. The installed package names them plainly (no pkg-config step for users).
set(sb_objects $<TARGET_OBJECTS:softbreak_objects>)
if(SOFTBREAK_BUILD_RENDER)
  add_subdirectory(render)
  list(APPEND sb_objects $<TARGET_OBJECTS:softbreak_render_objects>)
endif()

add_library(softbreak SHARED ${sb_objects})
add_library(softbreak_static STATIC ${sb_objects})
foreach(t softbreak softbreak_static)
  target_include_directories(${t} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
endforeach()
# SB_API: users of the shared library get SOFTBREAK_SHARED from it (dllimport on Windows); the
# objects are compiled with it (and SOFTBREAK_BUILDING: dllexport).
target_compile_definitions(softbreak INTERFACE SOFTBREAK_SHARED)
target_link_libraries(softbreak PRIVATE ccd Threads::Threads $<BUILD_INTERFACE:softbreak_flags>)
target_link_libraries(softbreak_static PUBLIC ccd Threads::Threads PRIVATE $<BUILD_INTERFACE:softbreak_flags>)
if(SOFTBREAK_BUILD_RENDER)
  target_link_libraries(softbreak PRIVATE PkgConfig::OSMESA PkgConfig::PNG)
  target_link_libraries(softbreak_static PUBLIC
    $<BUILD_INTERFACE:PkgConfig::OSMESA> $<BUILD_INTERFACE:PkgConfig::PNG>
    $<INSTALL_INTERFACE:${OSMESA_LIBRARIES}> $<INSTALL_INTERFACE:${PNG_LIBRARIES}>)
endif()
# The static library is C++: a program whose link language is C (project(x C)) gets the C++
# runtime from its link interface (libstdc++ and libm with GCC), the libraries the C++ compiler
# links implicitly and the C compiler does not.
set(sb_cxx_runtime ${CMAKE_CXX_IMPLICIT_LINK_LIBRARIES})
if(CMAKE_C_IMPLICIT_LINK_LIBRARIES)
  list(REMOVE_ITEM sb_cxx_runtime ${CMAKE_C_IMPLICIT_LINK_LIBRARIES})
endif()
target_link_libraries(softbreak_static INTERFACE ${sb_cxx_runtime})
set_target_properties(softbreak PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
set_target_properties(softbreak_static PROPERTIES OUTPUT_NAME softbreak)
add_library(softbreak::softbreak ALIAS softbreak)
add_library(softbreak::softbreak_static ALIAS softbreak_static)
set(sb_installed softbreak softbreak_static)

# softbreak::softbreak_render, for the users who linked it when it was a library of its own: the
# shared library, which has the renderer in it.
if(SOFTBREAK_BUILD_RENDER)
  add_library(softbreak_render INTERFACE)
  target_link_libraries(softbreak_render INTERFACE softbreak)
  add_library(softbreak::softbreak_render ALIAS softbreak_render)
  list(APPEND sb_installed softbreak_render)
endif()

install(TARGETS ${sb_installed} EXPORT softbreakTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
