file(GLOB WS_SCENES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(WS_SCENES_SOURCES)
  add_library(wheelsight_scenes STATIC ${WS_SCENES_SOURCES})
  set(WS_SCENES_SCOPE PUBLIC)
else()  # a module whose sources have not landed yet
  add_library(wheelsight_scenes INTERFACE)
  set(WS_SCENES_SCOPE INTERFACE)
endif()
target_include_directories(wheelsight_scenes ${WS_SCENES_SCOPE} ${PROJECT_SOURCE_DIR})
target_link_libraries(wheelsight_scenes ${WS_SCENES_SCOPE} wheelsight_core)
if(WS_SCENES_SOURCES)
  # tinygltf parses the container; images are decoded with OpenCV (no stb needed).
  target_link_libraries(wheelsight_scenes PRIVATE TinyGLTF::TinyGLTF)
endif()
