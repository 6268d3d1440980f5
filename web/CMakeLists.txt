# The preview page: web/src plus the npm packages it runs on (three, draco3d, protobufjs, pinned by
# web/package-lock.json and installed into web/node_modules by scripts/setup.sh with `npm ci`), put
# together in <build>/preview, the folder essgraph-web serves. Nothing is fetched when the page runs.
set(_nm ${CMAKE_CURRENT_SOURCE_DIR}/node_modules)
if(NOT EXISTS ${_nm}/three/build/three.module.js)
  message(FATAL_ERROR "web/node_modules is missing: run scripts/setup.sh (it runs npm ci in web/)")
endif()
set(ESSGRAPH_WEB_OUT ${CMAKE_BINARY_DIR}/preview)
set(ESSGRAPH_WEB_OUT ${ESSGRAPH_WEB_OUT} PARENT_SCOPE)
# source|destination pairs
set(_files
  ${CMAKE_CURRENT_SOURCE_DIR}/src/index.html|index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/src/app.js|app.js
  ${CMAKE_CURRENT_SOURCE_DIR}/src/grpcweb.js|grpcweb.js
  ${CMAKE_CURRENT_SOURCE_DIR}/src/frames.js|frames.js
  ${CMAKE_CURRENT_SOURCE_DIR}/src/path.js|path.js
  ${PROJECT_SOURCE_DIR}/proto/essgraph/v1/essgraph.proto|essgraph.proto
  ${_nm}/three/build/three.module.js|vendor/three.module.js
  ${_nm}/three/examples/jsm/controls/OrbitControls.js|vendor/addons/controls/OrbitControls.js
  ${_nm}/three/examples/jsm/loaders/GLTFLoader.js|vendor/addons/loaders/GLTFLoader.js
  ${_nm}/three/examples/jsm/loaders/DRACOLoader.js|vendor/addons/loaders/DRACOLoader.js
  # three's DRACOLoader runs Google's Draco decoder in workers from these (the glTF build of the decoder).
  ${_nm}/three/examples/jsm/libs/draco/gltf/draco_wasm_wrapper.js|vendor/draco-gltf/draco_wasm_wrapper.js
  ${_nm}/three/examples/jsm/libs/draco/gltf/draco_decoder.wasm|vendor/draco-gltf/draco_decoder.wasm
  ${_nm}/three/examples/jsm/utils/BufferGeometryUtils.js|vendor/addons/utils/BufferGeometryUtils.js
  ${_nm}/three/examples/jsm/libs/meshopt_decoder.module.js|vendor/addons/libs/meshopt_decoder.module.js
  ${_nm}/protobufjs/dist/protobuf.min.js|vendor/protobuf.min.js
  # Google's Draco decoder (npm draco3d): the Emscripten build runs in browsers too (it detects them).
  ${_nm}/draco3d/draco_decoder_nodejs.js|vendor/draco_decoder.js
  ${_nm}/draco3d/draco_decoder.wasm|vendor/draco_decoder.wasm)
set(_outputs)
foreach(_pair IN LISTS _files)
  string(REPLACE "|" ";" _pair ${_pair})
  list(GET _pair 0 _src)
  list(GET _pair 1 _dst)
  add_custom_command(OUTPUT ${ESSGRAPH_WEB_OUT}/${_dst}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${_src} ${ESSGRAPH_WEB_OUT}/${_dst}
                     DEPENDS ${_src})
  list(APPEND _outputs ${ESSGRAPH_WEB_OUT}/${_dst})
endforeach()
add_custom_target(essgraph_web_page ALL DEPENDS ${_outputs})
