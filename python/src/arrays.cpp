// SPDX-License-Identifier: MIT
#include "arrays.hpp"

#include <cstring>

#include "gmf/core/error.hpp"

namespace gmf::python {

namespace {

std::string shape_of(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
    return s + (a.ndim() == 1 ? ",)" : ")");
}

py::array as_array(const py::handle& object, const char* name) {
    if (object.is_none()) throw InvalidArgument(std::string(name) + ": None is not an array");
    return py::array::ensure(object);
}

// The array as C-contiguous float64 with shape (N, cols); ValueError (InvalidArgument) otherwise.
py::array_t<double, py::array::c_style | py::array::forcecast> real_rows(const py::handle& object,
                                                                         const char* name,
                                                                         py::ssize_t cols) {
    py::array a = as_array(object, name);
    if (!a) throw InvalidArgument(std::string(name) + ": not an array");
    const char kind = a.dtype().kind();
    if (kind != 'f') {
        throw InvalidArgument(std::string(name) + ": dtype " + std::string(py::str(a.dtype())) +
                              "; expected float32 or float64 coordinates");
    }
    if (a.ndim() != 2 || a.shape(1) != cols) {
        throw InvalidArgument(std::string(name) + ": shape " + shape_of(a) + "; expected (N, " +
                              std::to_string(cols) + ")");
    }
    return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
}

}  // namespace

std::vector<Eigen::Vector3d> vectors_from_array(const py::handle& array, const char* name) {
    const auto a = real_rows(array, name, 3);
    const auto r = a.unchecked<2>();
    std::vector<Eigen::Vector3d> out(static_cast<std::size_t>(a.shape(0)));
    for (py::ssize_t i = 0; i < a.shape(0); ++i) out[i] = {r(i, 0), r(i, 1), r(i, 2)};
    return out;
}

py::array_t<double> array_from_vectors(const std::vector<Eigen::Vector3d>& v) {
    py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t(3)});
    auto w = a.mutable_unchecked<2>();
    for (std::size_t i = 0; i < v.size(); ++i)
        for (int k = 0; k < 3; ++k) w(i, k) = v[i][k];
    return a;
}

py::array_t<double> array_from_matrix(const Eigen::MatrixXd& m) {
    py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
    auto w = a.mutable_unchecked<2>();
    for (Eigen::Index i = 0; i < m.rows(); ++i)
        for (Eigen::Index j = 0; j < m.cols(); ++j) w(i, j) = m(i, j);
    return a;
}

Eigen::Matrix4d matrix4_from_array(const py::handle& array, const char* name) {
    const auto a = real_rows(array, name, 4);
    if (a.shape(0) != 4) {
        throw InvalidArgument(std::string(name) + ": shape " + shape_of(a) + "; expected (4, 4)");
    }
    const auto r = a.unchecked<2>();
    Eigen::Matrix4d T;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) T(i, j) = r(i, j);
    return T;
}

ColorImage image_from_array(const py::handle& array, const char* name) {
    py::array a = as_array(array, name);
    if (!a) throw InvalidArgument(std::string(name) + ": not an array");
    if (!a.dtype().is(py::dtype::of<std::uint8_t>())) {
        throw InvalidArgument(std::string(name) + ": dtype " + std::string(py::str(a.dtype())) +
                              "; expected uint8 RGB");
    }
    if (a.ndim() != 3 || a.shape(2) != 3 || a.shape(0) == 0 || a.shape(1) == 0) {
        throw InvalidArgument(std::string(name) + ": shape " + shape_of(a) +
                              "; expected (H, W, 3) RGB");
    }
    const auto c = py::array_t<std::uint8_t, py::array::c_style>::ensure(a);
    ColorImage im;
    im.height = static_cast<int>(c.shape(0));
    im.width = static_cast<int>(c.shape(1));
    im.data.assign(c.data(), c.data() + c.size());
    return im;
}

py::array_t<std::uint8_t> array_from_image(const ColorImage& image) {
    py::array_t<std::uint8_t> a({py::ssize_t(image.height), py::ssize_t(image.width), py::ssize_t(3)});
    if (!image.data.empty()) std::memcpy(a.mutable_data(), image.data.data(), image.data.size());
    return a;
}

PointCloud cloud_from_object(const py::handle& object, const char* name) {
    if (py::isinstance<PointCloud>(object)) return object.cast<PointCloud>();
    PointCloud c;
    c.points = vectors_from_array(object, name);
    validate_point_cloud(c, name);
    return c;
}

py::array_t<bool> array_from_mask(const std::vector<std::uint8_t>& mask) {
    py::array_t<bool> a(static_cast<py::ssize_t>(mask.size()));
    bool* w = a.mutable_data();
    for (std::size_t i = 0; i < mask.size(); ++i) w[i] = mask[i] != 0;
    return a;
}

std::vector<std::uint8_t> mask_from_array(const py::handle& array, const char* name) {
    py::array a = as_array(array, name);
    if (!a || a.ndim() != 1) {
        throw InvalidArgument(std::string(name) + ": expected a 1-D array of booleans or 0/1");
    }
    const char kind = a.dtype().kind();
    if (kind != 'b' && kind != 'i' && kind != 'u') {
        throw InvalidArgument(std::string(name) + ": dtype " + std::string(py::str(a.dtype())) +
                              "; expected bool or integer 0/1");
    }
    const auto b = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
    std::vector<std::uint8_t> out(static_cast<std::size_t>(b.size()));
    for (py::ssize_t i = 0; i < b.size(); ++i) {
        const std::int64_t v = b.data()[i];
        if (v != 0 && v != 1) {
            throw InvalidArgument(std::string(name) + ": value " + std::to_string(v) + " at " +
                                  std::to_string(i) + "; expected 0 or 1");
        }
        out[i] = static_cast<std::uint8_t>(v);
    }
    return out;
}

}  // namespace gmf::python
