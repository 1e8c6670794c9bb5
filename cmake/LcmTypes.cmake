# LCM message types: discovery of LCM (pkg-config), lcm-gen and Java, and
# coman_lcm_generate(), which runs lcm-gen at build time on a list of .lcm files and
# produces, per language asked for:
#
#   C++     headers in <OUTPUT_DIR>/cpp/<package path>/<type>.hpp, exposed through an
#           INTERFACE library (include dir <OUTPUT_DIR>/cpp, links LCM):
#             #include "coman/joint_state_t.hpp"
#   Python  one module per type in <OUTPUT_DIR>/python/<PYTHON_PACKAGE path>/, plus an
#           __init__.py importing every type, so the types can live in a package other
#           than the LCM package name (coman.msgs for package coman).  lcm-gen writes a
#           module per type that does not name its package as long as no type contains
#           another user type; nested types are refused (they would `import coman.x`).
#   Java    classes compiled with javac against lcm.jar into <OUTPUT_DIR>/java/<JAR_NAME>
#
#   coman_lcm_generate(
#     SOURCES <file.lcm>...
#     [OUTPUT_DIR <dir>]                       default ${CMAKE_CURRENT_BINARY_DIR}/lcmgen
#     [CPP_TARGET <name>]                      INTERFACE library with the headers
#     [PYTHON_TARGET <name> PYTHON_PACKAGE <dotted.name> [PYTHON_FILES_VAR <var>]]
#     [JAVA_TARGET <name> JAR_NAME <file.jar> [JAR_VAR <var>]])
#
# Every generated file is the OUTPUT of a custom command that DEPENDS on its .lcm file and
# on lcm-gen, so editing a .lcm regenerates only what comes from it.  The .lcm files are
# also configure dependencies: the list of types (struct names) is read from them when
# CMake runs, and adding a struct re-runs CMake.
#
# Variables set when this file is included:
#   LCM_GEN_EXECUTABLE   lcm-gen (the one of the LCM found by pkg-config, e.g. /usr/bin)
#   LCM_VERSION          from pkg-config
#   LCM_JAR              lcm.jar (pkg-config lcm-java classpath, or /usr/share/java/lcm.jar)
#   PkgConfig::LCM       imported target: LCM's C library (Debian's lcm.pc needs glib-2.0)

# Script mode, run by the Python rule below:
#   cmake -DCOMAN_LCM_FIXUP_PY=<lcm-gen output> -DCOMAN_LCM_FIXUP_OUT=<module> -P LcmTypes.cmake
# copies one generated module, turning lcm-gen 1.3.1's `x = map(bool, ...)` (boolean arrays:
# a one-shot iterator under Python 3, not subscriptable, fails on re-encoding) into a list.
if(CMAKE_SCRIPT_MODE_FILE AND DEFINED COMAN_LCM_FIXUP_PY)
  file(READ "${COMAN_LCM_FIXUP_PY}" _py)
  string(REGEX REPLACE "= map\\(bool, ([^\n]*)\\)\n" "= list(map(bool, \\1))\n" _py "${_py}")
  file(WRITE "${COMAN_LCM_FIXUP_OUT}" "${_py}")
  return()
endif()

include_guard(GLOBAL)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET GLOBAL lcm)
pkg_get_variable(_coman_lcm_prefix lcm prefix)

# Prefer the lcm-gen installed with the library (a virtual environment on PATH may carry
# another version, e.g. PyPI's).
find_program(LCM_GEN_EXECUTABLE lcm-gen HINTS "${_coman_lcm_prefix}/bin" NO_DEFAULT_PATH)
find_program(LCM_GEN_EXECUTABLE lcm-gen)
if(NOT LCM_GEN_EXECUTABLE)
  message(FATAL_ERROR "lcm-gen not found (Debian: apt-get install liblcm-bin)")
endif()

set(_coman_lcm_primitive_types
    int8_t int16_t int32_t int64_t byte float double string boolean)

# Strip // and /* */ comments from LCM source text.
function(_coman_lcm_strip_comments text out_var)
  set(t "${text}")
  while(TRUE)
    string(FIND "${t}" "/*" b)
    if(b EQUAL -1)
      break()
    endif()
    string(SUBSTRING "${t}" ${b} -1 rest)
    string(FIND "${rest}" "*/" e)
    if(e EQUAL -1)
      string(SUBSTRING "${t}" 0 ${b} t)
      break()
    endif()
    string(SUBSTRING "${t}" 0 ${b} head)
    math(EXPR e "${e} + 2")
    string(SUBSTRING "${rest}" ${e} -1 tail)
    set(t "${head} ${tail}")
  endwhile()
  string(REGEX REPLACE "//[^\n]*" "" t "${t}")
  set(${out_var} "${t}" PARENT_SCOPE)
endfunction()

# Read package and struct names of one .lcm file.
#   <prefix>_PACKAGE  dotted package ("" if none)
#   <prefix>_TYPES    struct names
#   <prefix>_NESTED   TRUE if a member has a user-defined type
function(_coman_lcm_parse file prefix)
  file(READ "${file}" text)
  _coman_lcm_strip_comments("${text}" text)
  # One statement per line: ';' is also CMake's list separator, keep it out of lists.
  string(REGEX REPLACE "[\r\n\t]" " " text "${text}")
  string(REPLACE ";" "\n" text "${text}")
  set(ws "[ \t\r\n]")
  set(pkg "")
  if(text MATCHES "(^|[^A-Za-z0-9_])package${ws}+([A-Za-z_][A-Za-z0-9_.]*)")
    set(pkg "${CMAKE_MATCH_2}")
  endif()
  string(REGEX MATCHALL "(^|[^A-Za-z0-9_])struct${ws}+[A-Za-z_][A-Za-z0-9_]*" decls "${text}")
  set(types "")
  foreach(d IN LISTS decls)
    string(REGEX REPLACE "^.*struct${ws}+" "" name "${d}")
    list(APPEND types "${name}")
  endforeach()
  if(NOT types)
    message(FATAL_ERROR "${file}: no struct found")
  endif()
  # Member statements: everything between braces, one per line (';' became '\n').
  set(nested FALSE)
  string(REGEX MATCHALL "{[^}]*}" bodies "${text}")
  foreach(body IN LISTS bodies)
    string(REGEX REPLACE "[{}]" "" body "${body}")
    string(REGEX MATCHALL "[^\n]+" stmts "${body}")
    foreach(s IN LISTS stmts)
      string(STRIP "${s}" s)
      if(s MATCHES "^([A-Za-z_][A-Za-z0-9_.]*)${ws}")
        set(t "${CMAKE_MATCH_1}")
        if(NOT t STREQUAL "const" AND NOT t IN_LIST _coman_lcm_primitive_types)
          set(nested TRUE)
        endif()
      endif()
    endforeach()
  endforeach()
  set(${prefix}_PACKAGE "${pkg}" PARENT_SCOPE)
  set(${prefix}_TYPES "${types}" PARENT_SCOPE)
  set(${prefix}_NESTED ${nested} PARENT_SCOPE)
endfunction()

function(coman_lcm_generate)
  cmake_parse_arguments(PARSE_ARGV 0 arg ""
    "OUTPUT_DIR;CPP_TARGET;PYTHON_TARGET;PYTHON_PACKAGE;PYTHON_FILES_VAR;JAVA_TARGET;JAR_NAME;JAR_VAR"
    "SOURCES")
  if(arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "coman_lcm_generate: unknown arguments ${arg_UNPARSED_ARGUMENTS}")
  endif()
  if(NOT arg_SOURCES)
    message(FATAL_ERROR "coman_lcm_generate: no SOURCES")
  endif()
  if(NOT arg_OUTPUT_DIR)
    set(arg_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/lcmgen")
  endif()
  set(out "${arg_OUTPUT_DIR}")

  set(all_types "")
  set(all_packages "")
  set(hpp_files "")
  set(py_files "")
  set(java_files "")
  foreach(src IN LISTS arg_SOURCES)
    get_filename_component(src "${src}" ABSOLUTE)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${src}")
    _coman_lcm_parse("${src}" lcm)
    get_filename_component(stem "${src}" NAME_WE)
    string(REPLACE "." "/" pkg_dir "${lcm_PACKAGE}")
    list(APPEND all_packages "${lcm_PACKAGE}")
    foreach(t IN LISTS lcm_TYPES)
      if(t IN_LIST all_types)
        message(FATAL_ERROR "${src}: type ${t} defined twice")
      endif()
    endforeach()
    list(APPEND all_types ${lcm_TYPES})

    if(arg_CPP_TARGET)
      set(outs "")
      foreach(t IN LISTS lcm_TYPES)
        list(APPEND outs "${out}/cpp/${pkg_dir}/${t}.hpp")
      endforeach()
      add_custom_command(
        OUTPUT ${outs}
        COMMAND "${LCM_GEN_EXECUTABLE}" --cpp --cpp-std c++11 --cpp-hpath "${out}/cpp" "${src}"
        DEPENDS "${src}" "${LCM_GEN_EXECUTABLE}"
        COMMENT "lcm-gen (C++) ${stem}.lcm"
        VERBATIM)
      list(APPEND hpp_files ${outs})
    endif()

    if(arg_PYTHON_TARGET)
      if(lcm_NESTED)
        message(FATAL_ERROR "${src}: a member of user-defined type; the generated Python would "
                            "import it as ${lcm_PACKAGE}.<type>, which PYTHON_PACKAGE "
                            "${arg_PYTHON_PACKAGE} does not provide")
      endif()
      # Each file gets its own lcm-gen output folder: lcm-gen also rewrites the package's
      # __init__.py, which parallel runs must not share.  The modules are then copied into
      # the package folder, whose __init__.py is ours (written below).
      string(REPLACE "." "/" py_pkg_dir "${arg_PYTHON_PACKAGE}")
      set(stage "${out}/python-stage/${stem}")
      set(outs "")
      set(copies "")
      foreach(t IN LISTS lcm_TYPES)
        list(APPEND outs "${out}/python/${py_pkg_dir}/${t}.py")
        list(APPEND copies COMMAND "${CMAKE_COMMAND}"
             "-DCOMAN_LCM_FIXUP_PY=${stage}/${pkg_dir}/${t}.py"
             "-DCOMAN_LCM_FIXUP_OUT=${out}/python/${py_pkg_dir}/${t}.py"
             -P "${CMAKE_CURRENT_FUNCTION_LIST_FILE}")
      endforeach()
      add_custom_command(
        OUTPUT ${outs}
        COMMAND "${CMAKE_COMMAND}" -E rm -rf "${stage}"
        COMMAND "${LCM_GEN_EXECUTABLE}" --python --ppath "${stage}" "${src}"
        ${copies}
        DEPENDS "${src}" "${LCM_GEN_EXECUTABLE}" "${CMAKE_CURRENT_FUNCTION_LIST_FILE}"
        COMMENT "lcm-gen (Python) ${stem}.lcm"
        VERBATIM)
      list(APPEND py_files ${outs})
    endif()

    if(arg_JAVA_TARGET)
      set(outs "")
      foreach(t IN LISTS lcm_TYPES)
        list(APPEND outs "${out}/java/src/${pkg_dir}/${t}.java")
      endforeach()
      add_custom_command(
        OUTPUT ${outs}
        COMMAND "${LCM_GEN_EXECUTABLE}" --java --jpath "${out}/java/src" "${src}"
        DEPENDS "${src}" "${LCM_GEN_EXECUTABLE}"
        COMMENT "lcm-gen (Java) ${stem}.lcm"
        VERBATIM)
      list(APPEND java_files ${outs})
    endif()
  endforeach()
  list(REMOVE_DUPLICATES all_packages)

  if(arg_CPP_TARGET)
    add_custom_target(${arg_CPP_TARGET}_gen DEPENDS ${hpp_files})
    add_library(${arg_CPP_TARGET} INTERFACE)
    add_dependencies(${arg_CPP_TARGET} ${arg_CPP_TARGET}_gen)
    # SYSTEM: lcm-gen's code is not ours to keep clean under stricter warning flags.
    target_include_directories(${arg_CPP_TARGET} SYSTEM INTERFACE "${out}/cpp")
    target_link_libraries(${arg_CPP_TARGET} INTERFACE PkgConfig::LCM)
    target_compile_features(${arg_CPP_TARGET} INTERFACE cxx_std_11)
    set_target_properties(${arg_CPP_TARGET} PROPERTIES
      COMAN_LCM_INCLUDE_DIR "${out}/cpp"
      COMAN_LCM_HEADERS "${hpp_files}")
  endif()

  if(arg_PYTHON_TARGET)
    list(LENGTH all_packages npkg)
    if(NOT arg_PYTHON_PACKAGE)
      message(FATAL_ERROR "coman_lcm_generate: PYTHON_TARGET needs PYTHON_PACKAGE")
    endif()
    if(npkg GREATER 1)
      message(FATAL_ERROR "coman_lcm_generate: PYTHON_PACKAGE maps one LCM package, got ${all_packages}")
    endif()
    string(REPLACE "." "/" py_pkg_dir "${arg_PYTHON_PACKAGE}")
    list(SORT all_types)
    set(imports "")
    set(names "")
    foreach(t IN LISTS all_types)
      string(APPEND imports "from .${t} import ${t}\n")
      string(APPEND names "    \"${t}\",\n")
    endforeach()
    # Written when CMake runs (and rewritten only when the list of types changes).  The
    # source folder relative to the project: an installed file names no machine's folders.
    file(RELATIVE_PATH _lcm_src_rel "${PROJECT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}")
    file(CONFIGURE OUTPUT "${out}/python/${py_pkg_dir}/__init__.py" CONTENT
"\"\"\"LCM types of LCM package '${all_packages}', generated by lcm-gen ${LCM_VERSION} at build time
from the project's ${_lcm_src_rel}/ (do not edit).\"\"\"
@imports@
__all__ = [
@names@]
" @ONLY)
    list(APPEND py_files "${out}/python/${py_pkg_dir}/__init__.py")
    add_custom_target(${arg_PYTHON_TARGET} ALL DEPENDS ${py_files})
    set_target_properties(${arg_PYTHON_TARGET} PROPERTIES
      COMAN_LCM_PYTHON_DIR "${out}/python/${py_pkg_dir}")
    if(arg_PYTHON_FILES_VAR)
      set(${arg_PYTHON_FILES_VAR} "${py_files}" PARENT_SCOPE)
    endif()
  endif()

  if(arg_JAVA_TARGET)
    if(NOT arg_JAR_NAME)
      message(FATAL_ERROR "coman_lcm_generate: JAVA_TARGET needs JAR_NAME")
    endif()
    find_package(Java 1.8 REQUIRED COMPONENTS Development)
    if(NOT LCM_JAR OR NOT EXISTS "${LCM_JAR}")
      message(FATAL_ERROR "lcm.jar not found (Debian: apt-get install liblcm-java); set LCM_JAR")
    endif()
    set(jar "${out}/java/${arg_JAR_NAME}")
    set(classes "${out}/java/classes")
    add_custom_command(
      OUTPUT "${jar}"
      COMMAND "${CMAKE_COMMAND}" -E rm -rf "${classes}"
      COMMAND "${CMAKE_COMMAND}" -E make_directory "${classes}"
      COMMAND "${Java_JAVAC_EXECUTABLE}" -nowarn -encoding UTF-8 -cp "${LCM_JAR}" -d "${classes}" ${java_files}
      COMMAND "${Java_JAR_EXECUTABLE}" cf "${jar}" -C "${classes}" .
      DEPENDS ${java_files} "${LCM_JAR}"
      COMMENT "javac + jar ${arg_JAR_NAME}"
      VERBATIM)
    add_custom_target(${arg_JAVA_TARGET} ALL DEPENDS "${jar}")
    set_target_properties(${arg_JAVA_TARGET} PROPERTIES COMAN_LCM_JAR "${jar}")
    if(arg_JAR_VAR)
      set(${arg_JAR_VAR} "${jar}" PARENT_SCOPE)
    endif()
  endif()
endfunction()

# lcm.jar: Debian's lcm-java.pc names it; fall back to the usual place.
if(NOT LCM_JAR)
  pkg_check_modules(_coman_lcm_java QUIET lcm-java)
  if(_coman_lcm_java_FOUND)
    pkg_get_variable(_coman_lcm_jar lcm-java classpath)
  endif()
  if(NOT _coman_lcm_jar)
    set(_coman_lcm_jar "/usr/share/java/lcm.jar")
  endif()
  set(LCM_JAR "${_coman_lcm_jar}" CACHE FILEPATH "lcm.jar (LCM's Java library, for javac and lcm-spy)")
endif()
