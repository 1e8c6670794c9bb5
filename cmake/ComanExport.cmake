# The installed CMake package: find_package(coman) gives coman::core, the pure math library
# (models, dynamics, controllers, criteria) with its headers.  In the wheel (scikit-build-core)
# it is installed inside the Python package, `coman.cmake_dir()` says where; a plain
# `cmake --install` puts it under the prefix's lib/ and include/.
# tests/python/test_self_contained.py builds a program against the installed package.
include(CMakePackageConfigHelpers)
if(SKBUILD)
  set(_coman_base "coman/")
else()
  set(_coman_base "")
endif()
set(COMAN_INSTALL_LIBDIR "${_coman_base}lib")
set(COMAN_INSTALL_INCLUDEDIR "${_coman_base}include")
set(COMAN_INSTALL_CMAKEDIR "${_coman_base}lib/cmake/coman")

set_target_properties(coman_core PROPERTIES EXPORT_NAME core)
install(TARGETS coman_core EXPORT comanTargets
        ARCHIVE DESTINATION ${COMAN_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${COMAN_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${COMAN_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/cpp/core/include/ DESTINATION ${COMAN_INSTALL_INCLUDEDIR})
install(EXPORT comanTargets NAMESPACE coman:: DESTINATION ${COMAN_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/comanConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/comanConfig.cmake
                              INSTALL_DESTINATION ${COMAN_INSTALL_CMAKEDIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/comanConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/comanConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/comanConfigVersion.cmake
        DESTINATION ${COMAN_INSTALL_CMAKEDIR})
