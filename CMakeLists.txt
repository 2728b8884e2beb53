cmake_minimum_required(VERSION 3.10)
project(v2x_perception)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

# AddressSanitizer + UndefinedBehaviorSanitizer for the C++ (README "Sanitizers"):
#   catkin_make -DV2X_SANITIZE=ON ... in a workspace of its own (tools/run-sanitizers).
option(V2X_SANITIZE "build with -fsanitize=address,undefined" OFF)
if(V2X_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CATKIN_COMPONENTS
  roscpp nodelet pluginlib message_generation std_msgs geometry_msgs sensor_msgs nav_msgs map_msgs
  visualization_msgs diagnostic_updater dynamic_reconfigure tf2 tf2_ros tf2_eigen tf2_geometry_msgs pcl_conversions)
find_package(catkin REQUIRED COMPONENTS ${CATKIN_COMPONENTS})
find_package(Eigen3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(PCL REQUIRED COMPONENTS common filters sample_consensus segmentation io)
find_package(octomap REQUIRED)

catkin_python_setup()

# Every msg/*.msg is generated; new files are picked up at the next build.
file(GLOB MSG_FILES RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/msg CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg)
add_message_files(FILES ${MSG_FILES})
file(GLOB SRV_FILES RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/srv CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/srv/*.srv)
add_service_files(FILES ${SRV_FILES})
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs nav_msgs)
# dynamic_reconfigure: cfg/*.cfg read their parameters from src/v2x_perception/tunables.py.
file(GLOB CFG_FILES RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cfg/*.cfg)
generate_dynamic_reconfigure_options(${CFG_FILES})

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ${PROJECT_NAME}_core ${PROJECT_NAME}_ros
  CATKIN_DEPENDS roscpp nodelet std_msgs geometry_msgs sensor_msgs nav_msgs map_msgs visualization_msgs
                 diagnostic_updater dynamic_reconfigure tf2_ros message_runtime
  DEPENDS EIGEN3 PCL OCTOMAP)

include_directories(include ${EIGEN3_INCLUDE_DIR})

# --- ROS-free core: STL, Eigen, OpenCV, PCL, OctoMap only -----------------------------------
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp)
add_library(${PROJECT_NAME}_core ${CORE_SOURCES})
target_include_directories(${PROJECT_NAME}_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS}
                           ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(${PROJECT_NAME}_core PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(${PROJECT_NAME}_core ${OpenCV_LIBS} ${PCL_LIBRARIES} ${OCTOMAP_LIBRARIES})

# --- ROS glue: messages, parameters, tf -----------------------------------------------------
file(GLOB ROS_SOURCES CONFIGURE_DEPENDS src/ros_interface/*.cpp)
add_library(${PROJECT_NAME}_ros ${ROS_SOURCES})
target_include_directories(${PROJECT_NAME}_ros SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME}_ros ${PROJECT_NAME}_core ${catkin_LIBRARIES})
add_dependencies(${PROJECT_NAME}_ros ${PROJECT_NAME}_generate_messages_cpp ${PROJECT_NAME}_gencfg
                 ${catkin_EXPORTED_TARGETS})

# --- nodelets: onInit() + PLUGINLIB_EXPORT_CLASS only ----------------------------------------
file(GLOB NODELET_SOURCES CONFIGURE_DEPENDS src/nodelets/*.cpp)
add_library(${PROJECT_NAME}_nodelets ${NODELET_SOURCES})
target_link_libraries(${PROJECT_NAME}_nodelets ${PROJECT_NAME}_ros)

# --- Python executables -----------------------------------------------------------------------
file(GLOB PY_SCRIPTS CONFIGURE_DEPENDS scripts/*)
if(PY_SCRIPTS)
  catkin_install_python(PROGRAMS ${PY_SCRIPTS} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()

install(TARGETS ${PROJECT_NAME}_core ${PROJECT_NAME}_ros ${PROJECT_NAME}_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
foreach(dir launch rviz config scenarios urdf)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
    install(DIRECTORY ${dir} DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
  endif()
endforeach()

# --- tests ------------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  # test/core/test_*.cpp: one gtest per file, linked against the ROS-free core only.
  file(GLOB CORE_TESTS CONFIGURE_DEPENDS test/core/test_*.cpp)
  foreach(test_src ${CORE_TESTS})
    get_filename_component(test_name ${test_src} NAME_WE)
    catkin_add_gtest(${test_name} ${test_src} test/gtest_main.cpp)
    target_link_libraries(${test_name} ${PROJECT_NAME}_core)
  endforeach()
  # test/ros_interface/test_*.cpp: conversions etc., no master needed.
  file(GLOB ROS_TESTS CONFIGURE_DEPENDS test/ros_interface/test_*.cpp)
  foreach(test_src ${ROS_TESTS})
    get_filename_component(test_name ${test_src} NAME_WE)
    catkin_add_gtest(${test_name} ${test_src} test/gtest_main.cpp)
    target_link_libraries(${test_name} ${PROJECT_NAME}_ros)
  endforeach()
  # test/rostest/*.test: integration tests with a master; test/python: pytest. Registered so that
  # `catkin_make run_tests && catkin_test_results` runs what tools/run-tests (make test) runs.
  find_package(rostest REQUIRED)
  file(GLOB ROSTESTS CONFIGURE_DEPENDS test/rostest/*.test)
  foreach(rostest_file ${ROSTESTS})
    add_rostest(${rostest_file})
  endforeach()
  catkin_run_tests_target("pytest" "test_python" "pytest-test_python.xml"
    COMMAND "/usr/bin/python3 -m pytest -q -p no:cacheprovider --junitxml=${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-test_python.xml ${CMAKE_CURRENT_SOURCE_DIR}/test/python"
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
endif()

# --- benchmarks (make bench) ------------------------------------------------------------------
find_package(benchmark QUIET)
if(benchmark_FOUND)
  file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS test/bench/bench_*.cpp)
  add_custom_target(benchmarks)
  foreach(bench_src ${BENCH_SOURCES})
    get_filename_component(bench_name ${bench_src} NAME_WE)
    add_executable(${bench_name} EXCLUDE_FROM_ALL ${bench_src})
    target_link_libraries(${bench_name} ${PROJECT_NAME}_core benchmark::benchmark)
    add_dependencies(benchmarks ${bench_name})
  endforeach()
endif()
