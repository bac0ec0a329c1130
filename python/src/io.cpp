// SPDX-License-Identifier: MIT
// gmf.PointCloud and the readers: clouds (PLY, PCD, KITTI .bin), colour images, 4x4 poses.
#include <pybind11/stl/filesystem.h>

#include "arrays.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"

namespace gmf::python {

namespace {

std::vector<Eigen::Vector3d> optional_vectors(const py::object& a, const char* name,
                                              std::size_t n) {
    if (a.is_none()) return {};
    auto v = vectors_from_array(a, name);
    if (v.size() != n) {
        throw InvalidArgument(std::string(name) + ": " + std::to_string(v.size()) + " rows for " +
                              std::to_string(n) + " points");
    }
    return v;
}

}  // namespace

void bind_io(py::module_& m) {
    py::class_<PointCloud>(m, "PointCloud",
                           "A point cloud: points (N, 3) in metres, optional colours (N, 3) in "
                           "[0, 1] and unit normals (N, 3); arrays are copies.")
        .def(py::init([](const py::object& points, const py::object& colors,
                         const py::object& normals) {
                 PointCloud c;
                 c.points = vectors_from_array(points, "points");
                 c.colors = optional_vectors(colors, "colors", c.points.size());
                 c.normals = optional_vectors(normals, "normals", c.points.size());
                 validate_point_cloud(c, "PointCloud");
                 return c;
             }),
             py::arg("points"), py::arg("colors") = py::none(), py::arg("normals") = py::none())
        .def_property_readonly("points", [](const PointCloud& c) { return array_from_vectors(c.points); })
        .def_property_readonly("colors", [](const PointCloud& c) { return array_from_vectors(c.colors); },
                               "(N, 3) RGB in [0, 1], or (0, 3) when the cloud has none")
        .def_property_readonly("normals", [](const PointCloud& c) { return array_from_vectors(c.normals); },
                               "(N, 3) unit normals, or (0, 3) when the cloud has none")
        .def("__len__", &PointCloud::size)
        .def("__repr__", [](const PointCloud& c) {
            return "gmf.PointCloud(" + std::to_string(c.size()) + " points" +
                   (c.has_colors() ? ", colours" : "") + (c.has_normals() ? ", normals" : "") + ")";
        });

    m.def(
        "read_point_cloud",
        [](const std::filesystem::path& path) {
            py::gil_scoped_release unlocked;
            return io::read_point_cloud(path);
        },
        py::arg("path"),
        "Reads a .ply, .pcd or KITTI .bin cloud; gmf.FormatError names the file and the problem.");
    m.def(
        "write_point_cloud",
        [](const std::filesystem::path& path, const PointCloud& cloud) {
            py::gil_scoped_release unlocked;
            io::write_point_cloud(path, cloud);
        },
        py::arg("path"), py::arg("cloud"), "Writes a .ply or .pcd cloud atomically.");
    m.def(
        "read_image",
        [](const std::filesystem::path& path) {
            ColorImage im;
            {
                py::gil_scoped_release unlocked;
                im = io::read_color_image(path);
            }
            return array_from_image(im);
        },
        py::arg("path"), "Reads a PNG or JPEG colour image as an (H, W, 3) uint8 RGB array.");
    m.def(
        "read_pose", [](const std::filesystem::path& path) { return array_from_matrix(io::read_pose(path)); },
        py::arg("path"), "Reads a 4x4 rigid transform (text, 4 rows of 4 numbers).");
}

}  // namespace gmf::python
