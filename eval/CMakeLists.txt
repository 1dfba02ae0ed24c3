file(GLOB WS_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(WS_EVAL_SOURCES)
  add_library(wheelsight_eval STATIC ${WS_EVAL_SOURCES})
  set(WS_EVAL_SCOPE PUBLIC)
else()  # a module whose sources have not landed yet
  add_library(wheelsight_eval INTERFACE)
  set(WS_EVAL_SCOPE INTERFACE)
endif()
target_include_directories(wheelsight_eval ${WS_EVAL_SCOPE} ${PROJECT_SOURCE_DIR})
# The scorer reads sequence and detections folders only: it never links the
# simulator (sensors, sim, scenes); the jobs that drive it are in jobs/.
target_link_libraries(wheelsight_eval ${WS_EVAL_SCOPE} wheelsight_core wheelsight_detect)
