# libFuzzer harnesses, one per reader of outside data (docs/hardening.md).
# Included only with -DWHEELSIGHT_FUZZ=ON and clang; the top-level
# CMakeLists.txt then compiles everything with
# -fsanitize=fuzzer-no-link,address,undefined and these executables link
# libFuzzer's main with -fsanitize=fuzzer. Build with `make fuzz`.
#
# The harnesses link the finished modules (core, scenes) and compile the
# few reader sources of other modules directly, so a half-done file
# elsewhere in sim/ or detect/ cannot block the fuzz build.
set(WS_FUZZ_TARGETS)
function(ws_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cc ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE wheelsight_core ${ARG_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set(WS_FUZZ_TARGETS ${WS_FUZZ_TARGETS} ${name} PARENT_SCOPE)
endfunction()

ws_fuzz_target(fuzz_gltf LIBS wheelsight_scenes)
ws_fuzz_target(fuzz_glb LIBS wheelsight_scenes)
ws_fuzz_target(fuzz_trajectory SOURCES ${PROJECT_SOURCE_DIR}/sim/trajectory.cc)
ws_fuzz_target(fuzz_sequence_manifest)
ws_fuzz_target(fuzz_tum_list)
ws_fuzz_target(fuzz_image)
ws_fuzz_target(fuzz_fakenect_pgm)
ws_fuzz_target(fuzz_detections_jsonl
               SOURCES ${PROJECT_SOURCE_DIR}/detect/detections.cc ${PROJECT_SOURCE_DIR}/detect/detections_io.cc)


# Live-source readers (live/*.cc): these need the whole live library and
# the sensors library under it, which clang 14 compiles as long as no lambda
# there captures a structured binding (a C++20 feature clang supports from
# 16). Off unless -DWHEELSIGHT_FUZZ_LIVE=ON; `make fuzz` turns it on
# (FUZZ_LIVE=0 leaves them out).
option(WHEELSIGHT_FUZZ_LIVE "Also build the live-source reader fuzz targets" OFF)
if(WHEELSIGHT_FUZZ_LIVE)
  ws_fuzz_target(fuzz_stereo_calib LIBS wheelsight_live)
  ws_fuzz_target(fuzz_fakenect_index LIBS wheelsight_live)
endif()

add_custom_target(fuzz_all DEPENDS ${WS_FUZZ_TARGETS})
