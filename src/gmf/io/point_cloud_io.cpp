// SPDX-License-Identifier: MIT
#include "gmf/io/point_cloud_io.hpp"

#include <cctype>
#include <new>
#include <string>
#include <system_error>

#include "gmf/core/error.hpp"
#include "gmf/io/kitti.hpp"
#include "gmf/io/pcd.hpp"
#include "gmf/io/ply.hpp"

namespace gmf::io {

namespace {

enum class Kind { kPly, kPcd, kBin };

Kind kind_of(const std::filesystem::path& path) {
    std::string ext = path.extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".ply") return Kind::kPly;
    if (ext == ".pcd") return Kind::kPcd;
    if (ext == ".bin") return Kind::kBin;
    throw FormatError(path.string() + ": unknown point cloud extension '" +
                      path.extension().string() + "' (supported: .ply, .pcd, .bin)");
}

}  // namespace

PointCloud read_point_cloud(const std::filesystem::path& path) {
    // Every count is checked against the file's size before it sizes an allocation, so what is
    // left is a file whose content is as large as it says: name it rather than let "std::bad_alloc"
    // reach the user.
    try {
        switch (kind_of(path)) {
            case Kind::kPly:
                return read_ply(path);
            case Kind::kPcd:
                return read_pcd(path);
            case Kind::kBin:
                break;
        }
        return read_kitti_bin(path).cloud;
    } catch (const std::bad_alloc&) {
        std::error_code ec;
        const auto bytes = std::filesystem::file_size(path, ec);
        throw IoError(path.string() + ": out of memory reading its " +
                      (ec ? std::string("points") : std::to_string(bytes) + " bytes of points"));
    }
}

void write_point_cloud(const std::filesystem::path& path, const PointCloud& cloud) {
    switch (kind_of(path)) {
        case Kind::kPly:
            write_ply(path, cloud);
            return;
        case Kind::kPcd:
            write_pcd(path, cloud);
            return;
        case Kind::kBin:
            break;
    }
    KittiScan scan;
    scan.cloud.points = cloud.points;
    write_kitti_bin(path, scan);
}

}  // namespace gmf::io
