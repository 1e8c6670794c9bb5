# LCM message types (one .lcm file per type, package coman), generated at build time:
#   coman_msgs          INTERFACE library: C++ headers, #include "coman/joint_state_t.hpp",
#                       include dir ${CMAKE_CURRENT_BINARY_DIR}/lcmgen/cpp, links LCM
#   coman_msgs_python   Python modules  -> lcmgen/python/coman/msgs/ (wheel: coman.msgs,
#                       with the .lcm files beside them)
#   coman_msgs_java     coman_msgs.jar  -> lcmgen/java/coman_msgs.jar (wheel: coman/share/)
#   coman_lcm_check     coman_lcm_check.jar, the headless lcm-spy check (`coman spy --check`)
include(${PROJECT_SOURCE_DIR}/cmake/LcmTypes.cmake)

option(COMAN_BUILD_LCM_JAVA "Build the Java LCM types (coman_msgs.jar, for lcm-spy)" ON)

set(COMAN_LCM_TYPES
  controller_status_t.lcm
  force_torque_t.lcm
  gains_ack_t.lcm
  gains_update_t.lcm
  joint_reference_t.lcm
  joint_state_t.lcm
  operator_command_t.lcm
  voltage_command_t.lcm
  walk_state_t.lcm
)

set(_java_args "")
if(COMAN_BUILD_LCM_JAVA)
  set(_java_args JAVA_TARGET coman_msgs_java JAR_NAME coman_msgs.jar JAR_VAR COMAN_MSGS_JAR)
endif()
coman_lcm_generate(
  SOURCES ${COMAN_LCM_TYPES}
  OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/lcmgen
  CPP_TARGET coman_msgs
  PYTHON_TARGET coman_msgs_python PYTHON_PACKAGE coman.msgs PYTHON_FILES_VAR COMAN_MSGS_PY_FILES
  ${_java_args})

if(COMAN_BUILD_LCM_JAVA)
  # The lcm-spy check tool: depends on lcm.jar only (it finds the types by reflection).
  set(_check_src ${CMAKE_CURRENT_SOURCE_DIR}/check/LcmSpyCheck.java)
  set(_check_classes ${CMAKE_CURRENT_BINARY_DIR}/lcmgen/java/check-classes)
  set(COMAN_LCM_CHECK_JAR ${CMAKE_CURRENT_BINARY_DIR}/lcmgen/java/coman_lcm_check.jar)
  add_custom_command(
    OUTPUT ${COMAN_LCM_CHECK_JAR}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${_check_classes}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_check_classes}
    COMMAND ${Java_JAVAC_EXECUTABLE} -Xlint:all -Xlint:-rawtypes -Xlint:-options -Werror
            -encoding UTF-8 -cp ${LCM_JAR} -d ${_check_classes} ${_check_src}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${COMAN_LCM_CHECK_JAR} -C ${_check_classes} .
    DEPENDS ${_check_src} ${LCM_JAR}
    COMMENT "javac + jar coman_lcm_check.jar"
    VERBATIM)
  add_custom_target(coman_lcm_check ALL DEPENDS ${COMAN_LCM_CHECK_JAR})
endif()

if(SKBUILD)
  # The .lcm sources go along: coman.lcm_schema reads field types and array lengths from
  # the very definitions the modules were generated from.
  install(FILES ${COMAN_MSGS_PY_FILES} ${COMAN_LCM_TYPES} DESTINATION coman/msgs)
  if(COMAN_BUILD_LCM_JAVA)
    install(FILES ${COMAN_MSGS_JAR} ${COMAN_LCM_CHECK_JAR} DESTINATION coman/share)
  endif()
endif()
