# SPDX-License-Identifier: MIT
# `cmake --install`: the gmf command and the shipped models (top-level CMakeLists.txt), and the
# library as a CMake package: headers, libgmf_core.a (+ libgmf_torch.a), and
# lib/cmake/gmf/gmfConfig.cmake giving gmf::core and gmf::torch (cmake/gmfConfig.cmake.in).
# examples/ is a project built against it; tests/install/install_test.sh checks the whole path.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(GMF_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/gmf)

# Two export sets, so that a user of gmf::core alone never needs LibTorch.
install(TARGETS gmf_core EXPORT gmfCoreTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT gmfCoreTargets NAMESPACE gmf:: DESTINATION ${GMF_INSTALL_CMAKEDIR})
set(gmf_header_excludes)
if(TARGET gmf_torch)
  install(TARGETS gmf_torch EXPORT gmfTorchTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT gmfTorchTargets NAMESPACE gmf:: DESTINATION ${GMF_INSTALL_CMAKEDIR})
else()
  # experiments/: only the report and the options are gmf::core; the studies are gmf::torch.
  # (pipeline/prepare_dataset.hpp stays: pipeline.hpp includes it; its function is gmf::torch's.)
  set(gmf_header_excludes PATTERN "models" EXCLUDE PATTERN "training" EXCLUDE
                          PATTERN "models.hpp" EXCLUDE PATTERN "training.hpp" EXCLUDE
                          PATTERN "experiments.hpp" EXCLUDE PATTERN "studies.hpp" EXCLUDE
                          PATTERN "model_variants.hpp" EXCLUDE PATTERN "rows.hpp" EXCLUDE
                          PATTERN "timing.hpp" EXCLUDE)
endif()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/src/gmf DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp" ${gmf_header_excludes})
install(FILES ${PROJECT_BINARY_DIR}/generated/gmf/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/gmf)

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/gmfConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/gmfConfig.cmake
                              INSTALL_DESTINATION ${GMF_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/gmfConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/gmfConfig.cmake ${PROJECT_BINARY_DIR}/gmfConfigVersion.cmake
        DESTINATION ${GMF_INSTALL_CMAKEDIR})
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/gmf)
