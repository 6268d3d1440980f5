# essgraph::core: the method, one folder per pipeline stage (data -> metric -> graph -> synth, with util
# beneath them). Eigen and OpenMesh only; no gRPC, Protobuf, Draco or image code here.
# essgraph::base: the header-only vocabulary beneath everything (Status), shared by core, the frame codec,
# the server and the thin clients, which must not link core.
add_library(essgraph_base INTERFACE)
add_library(essgraph::base ALIAS essgraph_base)
target_include_directories(essgraph_base INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/base/include)
target_compile_features(essgraph_base INTERFACE cxx_std_20)
# The constraint-file parser, its own target so that the thin clients can link it without core.
add_subdirectory(constraint_json)

add_library(essgraph_core STATIC
  src/util/file_util.cpp
  src/util/chunk_file.cpp
  src/util/parallel.cpp
  src/data/dataset.cpp
  src/data/mesh_io.cpp
  src/data/dataset_loader.cpp
  src/data/dataset_file.cpp
  src/data/skeleton.cpp
  src/data/bvh.cpp
  src/data/bvh_dataset.cpp
  src/data/retarget.cpp
  src/data/body/body_parts.cpp
  src/data/body/round_cone_field.cpp
  src/data/body/marching_tetrahedra.cpp
  src/data/body/relax.cpp
  src/data/body/decimate.cpp
  src/data/body/surface_check.cpp
  src/data/body/skin_weights.cpp
  src/data/body/body.cpp
  src/data/builtin/rig.cpp
  src/data/builtin/feet.cpp
  src/data/builtin/gait.cpp
  src/data/builtin/jump.cpp
  src/data/builtin/idle.cpp
  src/data/builtin/builtin.cpp
  src/metric/pose_distance.cpp
  src/metric/pose_kernel_portable.cpp
  src/metric/pose_kernel_avx2.cpp
  src/metric/pose_kernel_avx512.cpp
  src/metric/distance_matrix.cpp
  src/metric/distance_shards.cpp
  src/graph/transitions.cpp
  src/graph/essential_graph.cpp
  src/graph/graph_stats.cpp
  src/graph/built_graph.cpp
  src/graph/graph_file.cpp
  src/graph/graph_build.cpp
  src/graph/graph_load.cpp
  src/graph/verify_graph.cpp
  src/synth/constraints.cpp
  src/synth/resolve_constraints.cpp
  src/synth/synthesis_index.cpp
  src/synth/plan.cpp
  src/synth/path_search.cpp
  src/synth/pose_search.cpp
  src/synth/plan_svg.cpp
  src/synth/foot_sliding.cpp
  src/synth/poisson.cpp
  src/synth/interpolation.cpp
  src/synth/geodesic_kernel_portable.cpp
  src/synth/geodesic_kernel_avx2.cpp
  src/synth/motion_stream.cpp)
add_library(essgraph::core ALIAS essgraph_core)
target_include_directories(essgraph_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(essgraph_core
  PUBLIC essgraph::base essgraph::constraint_json Eigen3::Eigen Threads::Threads
  PRIVATE OpenMeshCore nlohmann_json::nlohmann_json essgraph_warnings)
target_compile_definitions(essgraph_core PRIVATE _USE_MATH_DEFINES)
# No multiply-add is fused behind the code's back: gcc fuses across statements by default, clang within one
# expression, so on a target whose baseline has FMA (aarch64, or a build tuned to the host CPU) the two would
# compute different bits. The geodesic AVX2 + FMA kernel below is the one exception, fused by design (the
# pose kernels write their FMAs out).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(essgraph_core PRIVATE -ffp-contract=off)
endif()
set_target_properties(essgraph_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The batched geodesic kernel (src/synth/geodesic_kernel.inc), compiled twice; nothing else is built with these
# flags. Both files hold builtins-only code over raw arrays: -fno-math-errno (nothing there reads errno) lets
# sqrt vectorise and -fno-trapping-math (nothing there reads the floating-point exception flags) lets the
# selects be if-converted; neither changes a computed value (no reassociation, no approximation, IEEE
# NaN and infinity kept). The second file also targets AVX2 + FMA and is only called where the CPU has
# them (runtime dispatch in interpolation.cpp); it fuses multiply-adds wherever the compiler finds them, so
# its results agree between compilers within the kernel's tolerance (tests/internal/geodesic_kernel_test.cpp),
# not bit for bit.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_kernel_flags -fno-math-errno -fno-trapping-math $<$<NOT:$<CONFIG:Debug>>:-ftree-vectorize>)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    list(APPEND _kernel_flags $<$<NOT:$<CONFIG:Debug>>:-fvect-cost-model=dynamic>)
  else()
    # The kernel combines its validity flags with & on purpose (no branch, so the loop vectorises).
    list(APPEND _kernel_flags -Wno-bitwise-instead-of-logical)
  endif()
  set_source_files_properties(src/synth/geodesic_kernel_portable.cpp PROPERTIES COMPILE_OPTIONS "${_kernel_flags}")
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
    set_source_files_properties(src/synth/geodesic_kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "${_kernel_flags};-mavx2;-mfma;-ffp-contract=fast")
  endif()
  # The batched pose-distance kernel (src/metric/pose_kernel.inc), compiled three times with the same
  # flags as the geodesic kernel's but never contracted (core's -ffp-contract=off holds here too), so that
  # the three compute the same bits (pose_kernel.h); the AVX-512 one prefers 512-bit vectors.
  set_source_files_properties(src/metric/pose_kernel_portable.cpp PROPERTIES COMPILE_OPTIONS "${_kernel_flags}")
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
    set_source_files_properties(src/metric/pose_kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "${_kernel_flags};-mavx2;-mfma")
    set_source_files_properties(src/metric/pose_kernel_avx512.cpp PROPERTIES COMPILE_OPTIONS
      "${_kernel_flags};-mavx512f;-mavx512dq;-mavx512vl;-mavx512bw;-mfma;-mprefer-vector-width=512")
  endif()
endif()
