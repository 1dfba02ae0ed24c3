cmake_minimum_required(VERSION 3.22)
project(wheelsight VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Layers point one way (core -> scenes -> sim -> sensors; detect sees only core).
set_property(GLOBAL PROPERTY GLOBAL_DEPENDS_NO_CYCLES ON)

option(WHEELSIGHT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(WHEELSIGHT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d video features2d highgui)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark QUIET)
find_package(CLI11 CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)

add_compile_definitions(WHEELSIGHT_VERSION="${PROJECT_VERSION}")

# One library per module; each module's CMakeLists.txt globs its own sources.
add_subdirectory(core)
add_subdirectory(scenes)
add_subdirectory(sim)
add_subdirectory(sensors)
add_subdirectory(detect)
add_subdirectory(eval)
add_subdirectory(tools)

enable_testing()
add_subdirectory(tests)
