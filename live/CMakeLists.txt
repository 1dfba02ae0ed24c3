file(GLOB WS_LIVE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(WS_LIVE_SOURCES)
  add_library(wheelsight_live STATIC ${WS_LIVE_SOURCES})
  set(WS_LIVE_SCOPE PUBLIC)
else()  # a module whose sources have not landed yet
  add_library(wheelsight_live INTERFACE)
  set(WS_LIVE_SCOPE INTERFACE)
endif()
target_include_directories(wheelsight_live ${WS_LIVE_SCOPE} ${PROJECT_SOURCE_DIR})
# Real cameras and recordings: libfreenect, OpenNI2, V4L2 through OpenCV
# videoio, the OpenCV window, and the detection pipeline for the runner.
# sensors for the Kinect calibration (raw -> depth) and the stereo matcher
# the live sources reuse.
find_package(PkgConfig REQUIRED)
pkg_check_modules(WS_FREENECT REQUIRED IMPORTED_TARGET libfreenect)
pkg_check_modules(WS_OPENNI2 REQUIRED IMPORTED_TARGET libopenni2)
target_link_libraries(wheelsight_live ${WS_LIVE_SCOPE} wheelsight_sensors wheelsight_detect opencv_videoio opencv_highgui
                      PkgConfig::WS_FREENECT PkgConfig::WS_OPENNI2 Threads::Threads)
