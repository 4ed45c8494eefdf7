# The operator console (console_server.h): HTTP and JSON beside the gRPC port, static files built
# into the binary.

# three.js and fflate from npm, installed once per build tree from the lock file (node and npm
# needed).
set(CONSOLE_NPM ${CMAKE_CURRENT_BINARY_DIR}/npm)
set(CONSOLE_LOCK ${CMAKE_CURRENT_SOURCE_DIR}/web/package-lock.json)
file(SHA256 ${CONSOLE_LOCK} console_lock_hash)
if(NOT EXISTS ${CONSOLE_NPM}/node_modules/three/package.json OR
   NOT console_lock_hash STREQUAL "${AFFORD_CONSOLE_NPM_LOCK}")
  find_program(NPM npm REQUIRED)
  file(MAKE_DIRECTORY ${CONSOLE_NPM})
  configure_file(web/package.json ${CONSOLE_NPM}/package.json COPYONLY)
  configure_file(${CONSOLE_LOCK} ${CONSOLE_NPM}/package-lock.json COPYONLY)
  message(STATUS "console: npm ci (three.js, fflate, puppeteer-core)")
  execute_process(COMMAND ${NPM} ci --no-audit --no-fund --silent
                  WORKING_DIRECTORY ${CONSOLE_NPM} RESULT_VARIABLE npm_result)
  if(NOT npm_result EQUAL 0)
    message(FATAL_ERROR "console: 'npm ci' in ${CONSOLE_NPM} failed: the console needs three.js "
                        "from the npm registry")
  endif()
  set(AFFORD_CONSOLE_NPM_LOCK ${console_lock_hash} CACHE INTERNAL "lock file npm ci ran for")
endif()
set(AFFORD_CONSOLE_NODE_MODULES ${CONSOLE_NPM}/node_modules CACHE INTERNAL "console npm packages")

# OrbitControls imports the bare name 'three', which a page resolves only with an import map
# (an inline script, refused by the console's Content-Security-Policy): point it at the file.
set(THREE ${CONSOLE_NPM}/node_modules/three)
file(READ ${THREE}/examples/jsm/controls/OrbitControls.js orbit_controls)
string(REPLACE "from 'three'" "from './three.module.js'" orbit_controls "${orbit_controls}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/OrbitControls.js "${orbit_controls}")

file(GLOB console_pages CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/*.html
     ${CMAKE_CURRENT_SOURCE_DIR}/web/*.js ${CMAKE_CURRENT_SOURCE_DIR}/web/*.css)
set(asset_args "")
foreach(page ${console_pages})
  get_filename_component(page_name ${page} NAME)
  list(APPEND asset_args "${page_name}=${page}")
endforeach()
list(APPEND asset_args "three/three.module.js=${THREE}/build/three.module.js"
     "three/three.core.js=${THREE}/build/three.core.js"
     "three/OrbitControls.js=${CMAKE_CURRENT_BINARY_DIR}/OrbitControls.js"
     "three/LICENSE=${THREE}/LICENSE"
     "fflate/fflate.js=${CONSOLE_NPM}/node_modules/fflate/esm/browser.js"
     "fflate/LICENSE=${CONSOLE_NPM}/node_modules/fflate/LICENSE")

add_executable(afford_embed_assets embed_assets.cc)
set(console_assets_cc ${CMAKE_CURRENT_BINARY_DIR}/console_assets.cc)
add_custom_command(OUTPUT ${console_assets_cc}
  COMMAND afford_embed_assets ${console_assets_cc} ${asset_args}
  DEPENDS afford_embed_assets ${console_pages} ${THREE}/build/three.module.js
          ${THREE}/build/three.core.js ${CMAKE_CURRENT_BINARY_DIR}/OrbitControls.js
          ${CONSOLE_NPM}/node_modules/fflate/esm/browser.js
  COMMENT "Embedding the console's pages and three.js")

afford_library(console
  SOURCES streaming_calls.cc console_server.cc http_listen.cc rpc_bridge.cc ${console_assets_cc}
  PUBLIC afford::proto gRPC::grpc++ absl::statusor
  PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json absl::strings)
