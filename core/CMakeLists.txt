# essgraph::core: the method. Eigen and OpenMesh only; no gRPC, Protobuf or Draco here.
file(GLOB ESSGRAPH_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(essgraph_core STATIC ${ESSGRAPH_CORE_SOURCES})
add_library(essgraph::core ALIAS essgraph_core)
target_include_directories(essgraph_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(essgraph_core
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE OpenMeshCore nlohmann_json::nlohmann_json ZLIB::ZLIB essgraph_warnings)
target_compile_definitions(essgraph_core PRIVATE _USE_MATH_DEFINES)
set_target_properties(essgraph_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The batched geodesic kernel (src/geodesic_kernel.inc), compiled twice; nothing else is built with these
# flags. Both files hold builtins-only code over raw arrays: -fno-math-errno (nothing there reads errno) lets
# sqrt vectorise and -fno-trapping-math (nothing there reads the floating-point exception flags) lets the
# selects be if-converted; neither changes a computed value (no reassociation, no approximation, IEEE
# NaN and infinity kept). The second file also targets AVX2 + FMA and is only called where the CPU has
# them (runtime dispatch in interpolation.cpp).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_kernel_flags -fno-math-errno -fno-trapping-math $<$<NOT:$<CONFIG:Debug>>:-ftree-vectorize>)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    list(APPEND _kernel_flags $<$<NOT:$<CONFIG:Debug>>:-fvect-cost-model=dynamic>)
  endif()
  set_source_files_properties(src/geodesic_kernel_portable.cpp PROPERTIES COMPILE_OPTIONS "${_kernel_flags}")
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
    set_source_files_properties(src/geodesic_kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "${_kernel_flags};-mavx2;-mfma")
  endif()
endif()
