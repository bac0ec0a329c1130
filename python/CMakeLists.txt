# SPDX-License-Identifier: MIT
# The `gmf` Python package (issue 18 item 2): python/gmf/__init__.py over the pybind11 module
# gmf._gmf (python/src/). Built into BUILD/python/gmf, so `PYTHONPATH=BUILD/python` imports it
# from the build tree; `cmake --install` puts it into the interpreter's dist-/site-packages under
# the prefix (GMF_PYTHON_INSTALL_DIR). Tested by python/tests with pytest (CTest: Python.Pytest).
file(GLOB GMF_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(gmf_python MODULE ${GMF_PYTHON_SOURCES})
set_target_properties(gmf_python PROPERTIES OUTPUT_NAME _gmf
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/gmf)
target_link_libraries(gmf_python PRIVATE gmf_core)
if(TARGET gmf_torch)
  target_link_libraries(gmf_python PRIVATE gmf_torch)
endif()
gmf_warnings(gmf_python)

# Where the package goes under the install prefix: the interpreter's own layout (Debian's
# python3 reads PREFIX/lib/python3.N/dist-packages for /usr and /usr/local).
if(NOT GMF_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
      "import sys, sysconfig; d = 'dist-packages' if 'dist-packages' in sysconfig.get_path('platlib') else 'site-packages'; print(f'lib/python{sys.version_info[0]}.{sys.version_info[1]}/{d}')"
    OUTPUT_VARIABLE gmf_python_dir OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  set(GMF_PYTHON_INSTALL_DIR ${gmf_python_dir} CACHE STRING
      "where `cmake --install` puts the gmf Python package, relative to the prefix")
endif()
# The installed module finds the shipped models beside it: PREFIX/share/gmf/models.
file(RELATIVE_PATH gmf_models_relative /prefix/${GMF_PYTHON_INSTALL_DIR}/gmf
     /prefix/${CMAKE_INSTALL_DATADIR}/gmf/models)
target_compile_definitions(gmf_python PRIVATE
  GMF_PYTHON_MODELS_RELATIVE="${gmf_models_relative}")

# The pure-Python part, next to the module in the build tree.
add_custom_command(TARGET gmf_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/gmf/__init__.py
          ${PROJECT_BINARY_DIR}/python/gmf/__init__.py)
install(TARGETS gmf_python LIBRARY DESTINATION ${GMF_PYTHON_INSTALL_DIR}/gmf)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/gmf/__init__.py DESTINATION ${GMF_PYTHON_INSTALL_DIR}/gmf)

if(GMF_BUILD_TESTS)
  add_test(NAME Python.Pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.Pytest PROPERTIES TIMEOUT 900 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;GMF_BINARY=$<TARGET_FILE:gmf>;GMF_SHARED_DIR=${PROJECT_SOURCE_DIR}/../shared;OMP_NUM_THREADS=2")
endif()
