file(GLOB WS_DETECT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(WS_DETECT_SOURCES)
  add_library(wheelsight_detect STATIC ${WS_DETECT_SOURCES})
  set(WS_DETECT_SCOPE PUBLIC)
else()  # a module whose sources have not landed yet
  add_library(wheelsight_detect INTERFACE)
  set(WS_DETECT_SCOPE INTERFACE)
endif()
target_include_directories(wheelsight_detect ${WS_DETECT_SCOPE} ${PROJECT_SOURCE_DIR})
target_link_libraries(wheelsight_detect ${WS_DETECT_SCOPE} wheelsight_core opencv_calib3d opencv_video opencv_features2d opencv_ximgproc)
# detect must never see ground truth: it links only core (frames), never sim or scenes.
