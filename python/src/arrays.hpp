// SPDX-License-Identifier: MIT
// numpy arrays <-> gmf's types for the Python module. Everything is copied (a cloud of 10^6
// points is 24 MB, negligible beside FPFH), so no Python object is shared with a call that runs
// without the GIL. A wrong shape or dtype is a ValueError naming the argument.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "gmf/core/image.hpp"
#include "gmf/core/point_cloud.hpp"

namespace gmf::python {

namespace py = pybind11;

// An (N, 3) array of any real dtype (cast to float64; ints are refused: a cloud of ints is almost
// always a mistake such as passing indices).
std::vector<Eigen::Vector3d> vectors_from_array(const py::handle& array, const char* name);
py::array_t<double> array_from_vectors(const std::vector<Eigen::Vector3d>& v);

// An (R, C) float64 array from an Eigen matrix, and back (checking the shape).
py::array_t<double> array_from_matrix(const Eigen::MatrixXd& m);
Eigen::Matrix4d matrix4_from_array(const py::handle& array, const char* name);

// An (H, W, 3) uint8 array, C-contiguous or not.
ColorImage image_from_array(const py::handle& array, const char* name);
py::array_t<std::uint8_t> array_from_image(const ColorImage& image);

// A gmf.PointCloud, or an (N, 3) array of points.
PointCloud cloud_from_object(const py::handle& object, const char* name);

py::array_t<bool> array_from_mask(const std::vector<std::uint8_t>& mask);
std::vector<std::uint8_t> mask_from_array(const py::handle& array, const char* name);

}  // namespace gmf::python
