// SPDX-License-Identifier: MIT
#include "gmf/io/pcd.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/detail/binary.hpp"
#include "gmf/io/detail/cloud_check.hpp"
#include "gmf/io/detail/text.hpp"

namespace gmf::io {

namespace {

using detail::fail;
using detail::quote;
using detail::ScalarType;

enum class Data { kAscii, kBinary };

struct Field {
    std::string name;
    std::size_t size = 4;
    char type = 'F';
    std::uint64_t count = 1;
    ScalarType scalar = ScalarType::kFloat32;
    std::size_t offset = 0;  // byte offset in a binary row
};

struct Header {
    std::vector<Field> fields;
    std::uint64_t points = 0;
    Data data = Data::kBinary;
    std::size_t body_offset = 0;
    int data_line = 0;
    std::size_t row_bytes = 0;
    std::uint64_t row_values = 0;  // ascii tokens per row
};

bool scalar_of(char type, std::size_t size, ScalarType* out) {
    switch (type) {
        case 'F':
            if (size == 4) *out = ScalarType::kFloat32;
            if (size == 8) *out = ScalarType::kFloat64;
            return size == 4 || size == 8;
        case 'I':
        case 'U': {
            const bool u = type == 'U';
            switch (size) {
                case 1:
                    *out = u ? ScalarType::kUInt8 : ScalarType::kInt8;
                    return true;
                case 2:
                    *out = u ? ScalarType::kUInt16 : ScalarType::kInt16;
                    return true;
                case 4:
                    *out = u ? ScalarType::kUInt32 : ScalarType::kInt32;
                    return true;
                case 8:
                    *out = u ? ScalarType::kUInt64 : ScalarType::kInt64;
                    return true;
                default:
                    return false;
            }
        }
        default:
            return false;
    }
}

std::uint64_t parse_count(std::string_view tok, const std::string& name, int ln,
                          std::string_view key) {
    std::uint64_t v = 0;
    if (!detail::parse_uint64(tok, &v)) {
        fail(name, ln, std::string(key) + ": expected a non-negative integer, got " + quote(tok));
    }
    return v;
}

Header parse_header(std::string_view bytes, const std::string& name) {
    detail::LineCursor cur(bytes);
    std::string_view line;
    Header h;
    std::vector<std::string_view> sizes, types, counts;
    bool have_fields = false, have_width = false, have_height = false, have_points = false;
    std::uint64_t width = 0, height = 0;
    // Hashed, so that a hostile header of 10^5 names costs no 10^10 comparisons. The views point
    // into `bytes`, which outlives this function.
    std::unordered_set<std::string_view> field_names;
    for (;;) {
        if (!cur.next(&line))
            fail(name, cur.line_number(), "missing DATA line (header ends early)");
        const int ln = cur.line_number();
        // Real headers are a few hundred bytes; a file of blank lines is not read to its end.
        if (cur.offset() > detail::kMaxLineBytes) {
            fail(name, ln, "no DATA line in the first 1 MiB (not a PCD header)");
        }
        const auto f = detail::split_fields(line);
        if (f.empty() || f[0].front() == '#') continue;
        const std::string_view key = f[0];
        const std::vector<std::string_view> args(f.begin() + 1, f.end());
        if (key == "VERSION" || key == "VIEWPOINT") {
            continue;  // no effect on the points (the viewpoint is a sensor pose, not applied)
        } else if (key == "FIELDS") {
            if (args.empty()) fail(name, ln, "FIELDS lists no field");
            for (std::string_view a : args) {
                if (a != "_" && !field_names.insert(a).second) {
                    fail(name, ln, "field twice: " + quote(a));
                }
                Field fd;
                fd.name = std::string(a);
                h.fields.push_back(std::move(fd));
            }
            have_fields = true;
        } else if (key == "SIZE") {
            sizes = args;
        } else if (key == "TYPE") {
            types = args;
        } else if (key == "COUNT") {
            counts = args;
        } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
            if (args.size() != 1) fail(name, ln, std::string(key) + ": expected one number");
            const std::uint64_t v = parse_count(args[0], name, ln, key);
            if (key == "WIDTH") width = v, have_width = true;
            if (key == "HEIGHT") height = v, have_height = true;
            if (key == "POINTS") h.points = v, have_points = true;
        } else if (key == "DATA") {
            if (args.size() != 1) fail(name, ln, "expected 'DATA ascii' or 'DATA binary'");
            if (args[0] == "ascii") {
                h.data = Data::kAscii;
            } else if (args[0] == "binary") {
                h.data = Data::kBinary;
            } else if (args[0] == "binary_compressed") {
                fail(name, ln, "DATA binary_compressed is not supported (convert to binary)");
            } else {
                fail(name, ln, "unknown DATA " + quote(args[0]) + " (expected ascii or binary)");
            }
            h.data_line = ln;
            break;
        } else {
            fail(name, ln, "unknown header keyword " + quote(key));
        }
    }
    const int ln = h.data_line;
    if (!have_fields) fail(name, ln, "no FIELDS line before DATA");
    if (sizes.size() != h.fields.size() || types.size() != h.fields.size()) {
        fail(name, ln,
             "SIZE and TYPE must have one entry per field (" + std::to_string(h.fields.size()) +
                 " fields, " + std::to_string(sizes.size()) + " sizes, " +
                 std::to_string(types.size()) + " types)");
    }
    if (!counts.empty() && counts.size() != h.fields.size()) {
        fail(name, ln, "COUNT must have one entry per field");
    }
    if (!have_width) fail(name, ln, "no WIDTH line before DATA");
    if (!have_height) height = 1;
    if (!have_points) {
        if (height != 0 && width > UINT64_MAX / height) fail(name, ln, "WIDTH * HEIGHT overflows");
        h.points = width * height;
    }
    if ((height != 0 && width > UINT64_MAX / height) || width * height != h.points) {
        fail(name, ln,
             "WIDTH * HEIGHT (" + std::to_string(width) + " x " + std::to_string(height) +
                 ") differs from POINTS " + std::to_string(h.points));
    }
    for (std::size_t k = 0; k < h.fields.size(); ++k) {
        Field& fd = h.fields[k];
        const std::uint64_t size = parse_count(sizes[k], name, ln, "SIZE");
        if (types[k].size() != 1 || size > 8 || !scalar_of(types[k][0], size, &fd.scalar)) {
            fail(name, ln,
                 "field " + fd.name + ": unsupported SIZE " + quote(sizes[k]) + " / TYPE " +
                     quote(types[k]));
        }
        fd.size = size;
        fd.type = types[k][0];
        fd.count = counts.empty() ? 1 : parse_count(counts[k], name, ln, "COUNT");
        if (fd.count == 0 || fd.count > (1u << 20)) {
            fail(name, ln,
                 "field " + fd.name + ": COUNT " + std::to_string(fd.count) + " out of range");
        }
        fd.offset = h.row_bytes;
        h.row_bytes += fd.size * fd.count;
        h.row_values += fd.count;
    }
    h.body_offset = cur.offset();
    return h;
}

enum Slot { kX, kY, kZ, kNx, kNy, kNz, kRgb, kNumSlots };

struct Plan {
    int field_of[kNumSlots];
    bool has_normal = false;
    bool has_color = false;
};

Plan plan_fields(const Header& h, const std::string& name) {
    static const char* const kNames[kNumSlots] = {"x",        "y",        "z",  "normal_x",
                                                  "normal_y", "normal_z", "rgb"};
    Plan plan;
    for (int s = 0; s < kNumSlots; ++s) plan.field_of[s] = -1;
    for (std::size_t k = 0; k < h.fields.size(); ++k) {
        const Field& fd = h.fields[k];
        for (int s = 0; s < kNumSlots; ++s) {
            if (fd.name != kNames[s] && !(s == kRgb && fd.name == "rgba")) continue;
            if (plan.field_of[s] >= 0) fail(name, h.data_line, "both rgb and rgba fields");
            if (fd.count != 1) fail(name, h.data_line, "field " + fd.name + " must have COUNT 1");
            if (s == kRgb && fd.size != 4) {
                fail(name, h.data_line, "field " + fd.name + " must have SIZE 4 (packed colour)");
            }
            plan.field_of[s] = static_cast<int>(k);
        }
    }
    if (plan.field_of[kX] < 0 || plan.field_of[kY] < 0 || plan.field_of[kZ] < 0) {
        fail(name, h.data_line, "FIELDS lacks x, y or z");
    }
    const int nn =
        (plan.field_of[kNx] >= 0) + (plan.field_of[kNy] >= 0) + (plan.field_of[kNz] >= 0);
    if (nn != 0 && nn != 3) fail(name, h.data_line, "FIELDS has only some of normal_x/y/z");
    plan.has_normal = nn == 3;
    plan.has_color = plan.field_of[kRgb] >= 0;
    return plan;
}

// One point's values; rgb keeps its raw 32 bits.
struct Row {
    double v[kNumSlots - 1] = {};
    std::uint32_t rgb = 0;
};

void add_point(const Row& r, const Plan& plan, const PcdOptions& options, std::uint64_t index,
               const std::string& name, int line, PointCloud* cloud) {
    static const char* const kNames[] = {"x", "y", "z", "normal_x", "normal_y", "normal_z"};
    const int n = plan.has_normal ? 6 : 3;
    for (int s = 0; s < n; ++s) {
        if (std::isnan(r.v[s])) {
            if (options.drop_nan) return;
            fail(name, line,
                 "point " + std::to_string(index) + ": " + kNames[s] +
                     " is NaN (organised clouds mark missing points so; use "
                     "PcdOptions::drop_nan to drop them)");
        }
        if (!std::isfinite(r.v[s])) {
            fail(name, line, "point " + std::to_string(index) + ": " + kNames[s] + " is infinite");
        }
    }
    cloud->points.emplace_back(r.v[kX], r.v[kY], r.v[kZ]);
    if (plan.has_normal) cloud->normals.emplace_back(r.v[kNx], r.v[kNy], r.v[kNz]);
    if (plan.has_color) {
        cloud->colors.emplace_back(double((r.rgb >> 16) & 0xff) / 255.0,
                                   double((r.rgb >> 8) & 0xff) / 255.0,
                                   double(r.rgb & 0xff) / 255.0);
    }
}

void parse_binary(std::string_view body, const Header& h, const Plan& plan,
                  const PcdOptions& options, const std::string& name, PointCloud* cloud) {
    const std::uint64_t need_rows = h.points;
    if (need_rows > body.size() / h.row_bytes || need_rows * h.row_bytes != body.size()) {
        fail(name, 0,
             "binary body has " + std::to_string(body.size()) + " bytes, but POINTS " +
                 std::to_string(h.points) + " x " + std::to_string(h.row_bytes) +
                 " bytes per point needs " +
                 (need_rows > body.size() / h.row_bytes ? std::string("more (truncated)")
                                                        : std::to_string(need_rows * h.row_bytes)));
    }
    cloud->points.reserve(h.points);
    for (std::uint64_t i = 0; i < h.points; ++i) {
        const char* row = body.data() + i * h.row_bytes;
        Row r;
        for (int s = 0; s < kRgb; ++s) {
            const int k = plan.field_of[s];
            if (k < 0) continue;
            const Field& fd = h.fields[k];
            r.v[s] = detail::load_scalar(row + fd.offset, fd.scalar, false);
        }
        if (plan.has_color) {
            r.rgb = static_cast<std::uint32_t>(
                detail::load_bits(row + h.fields[plan.field_of[kRgb]].offset, 4, false));
        }
        add_point(r, plan, options, i, name, 0, cloud);
    }
}

void parse_ascii(std::string_view body, const Header& h, const Plan& plan,
                 const PcdOptions& options, const std::string& name, PointCloud* cloud) {
    // A row takes at least one byte. The bound only stops hostile counts from allocating; a merely
    // truncated body is reported below, with the line and the count.
    if (h.points > body.size()) {
        fail(name, h.data_line,
             "POINTS " + std::to_string(h.points) + " is more than the " +
                 std::to_string(body.size()) + " bytes of the body can hold (truncated?)");
    }
    // A row needs a token and a separator per value: more rows than that cannot be there, so they
    // must not size the allocation (the truncation is reported where the body ends).
    cloud->points.reserve(
        std::min<std::uint64_t>(h.points, (body.size() + 1) / (2 * h.row_values)));
    detail::LineCursor cur(body);
    std::string_view line;
    const int base = h.data_line;
    std::vector<int> slot_of_field(h.fields.size(), -1);
    for (int s = 0; s < kNumSlots; ++s) {
        if (plan.field_of[s] >= 0) slot_of_field[plan.field_of[s]] = s;
    }
    for (std::uint64_t i = 0; i < h.points; ++i) {
        if (!cur.next_nonblank(&line)) {
            fail(name, detail::add_lines(base, cur.line_number()),
                 "truncated: " + std::to_string(i) + " of " + std::to_string(h.points) + " points");
        }
        const int ln = detail::add_lines(base, cur.line_number());
        const auto tok = detail::split_fields(line);
        if (tok.size() != h.row_values) {
            fail(name, ln,
                 "expected " + std::to_string(h.row_values) + " values, got " +
                     std::to_string(tok.size()));
        }
        Row r;
        std::size_t t = 0;
        for (std::size_t k = 0; k < h.fields.size(); ++k) {
            const Field& fd = h.fields[k];
            for (std::uint64_t c = 0; c < fd.count; ++c, ++t) {
                const int s = slot_of_field[k];
                if (s == kRgb) {
                    // Packed colour: a float's bits (PCL's PointXYZRGB) or an integer.
                    float f = 0;
                    std::int64_t iv = 0;
                    if (fd.type == 'F' && detail::parse_float(tok[t], &f)) {
                        std::memcpy(&r.rgb, &f, 4);
                    } else if (fd.type != 'F' && detail::parse_int64(tok[t], &iv) &&
                               iv >= INT32_MIN && iv <= UINT32_MAX) {
                        r.rgb = static_cast<std::uint32_t>(iv);
                    } else {
                        fail(name, ln, "field " + fd.name + ": bad packed colour " + quote(tok[t]));
                    }
                    continue;
                }
                double v = 0;
                if (!detail::parse_double(tok[t], &v)) {
                    fail(name, ln, "field " + fd.name + ": not a number: " + quote(tok[t]));
                }
                // A 4-byte F field holds a float, whatever digits the text spells.
                if (fd.type == 'F' && fd.size == 4) v = detail::round_to_float32(v);
                if (s >= 0) r.v[s] = v;
            }
        }
        add_point(r, plan, options, i, name, ln, cloud);
    }
    if (cur.next_nonblank(&line)) {
        fail(name, detail::add_lines(base, cur.line_number()),
             "more rows than POINTS " + std::to_string(h.points));
    }
}

}  // namespace

PointCloud parse_pcd(std::string_view bytes, const std::string& name, const PcdOptions& options) {
    const Header h = parse_header(bytes, name);
    const Plan plan = plan_fields(h, name);
    PointCloud cloud;
    const std::string_view body = bytes.substr(h.body_offset);
    if (h.data == Data::kBinary) {
        parse_binary(body, h, plan, options, name, &cloud);
    } else {
        parse_ascii(body, h, plan, options, name, &cloud);
    }
    return cloud;
}

PointCloud read_pcd(const std::filesystem::path& path, const PcdOptions& options) {
    return parse_pcd(MappedFile(path).bytes(), path.string(), options);
}

std::string format_pcd(const PointCloud& cloud, bool binary, const std::string& name) {
    detail::check_cloud_for_writing(cloud, name, /*float32=*/true);
    const bool normal = cloud.has_normals();
    const bool color = cloud.has_colors();
    const int nf = 3 + (normal ? 3 : 0) + (color ? 1 : 0);
    std::string out = "# .PCD v0.7 - Point Cloud Data file format (written by gmf)\nVERSION 0.7\n";
    out += std::string("FIELDS x y z") + (normal ? " normal_x normal_y normal_z" : "") +
           (color ? " rgb" : "") + "\nSIZE";
    for (int k = 0; k < nf; ++k) out += " 4";
    out += "\nTYPE";
    for (int k = 0; k < nf; ++k) out += (color && k == nf - 1) ? " U" : " F";
    out += "\nCOUNT";
    for (int k = 0; k < nf; ++k) out += " 1";
    const std::string n = std::to_string(cloud.size());
    out += "\nWIDTH " + n + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n + "\nDATA " +
           (binary ? "binary" : "ascii") + "\n";
    out.reserve(out.size() + cloud.size() * std::size_t(4 * nf));
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        float v[6];
        for (int k = 0; k < 3; ++k) v[k] = static_cast<float>(cloud.points[i][k]);
        for (int k = 0; k < 3 && normal; ++k) v[3 + k] = static_cast<float>(cloud.normals[i][k]);
        std::uint32_t rgb = 0;
        if (color) {
            const Eigen::Vector3d& c = cloud.colors[i];
            rgb = (std::uint32_t(detail::color_to_u8(c[0])) << 16) |
                  (std::uint32_t(detail::color_to_u8(c[1])) << 8) | detail::color_to_u8(c[2]);
        }
        const int nv = normal ? 6 : 3;
        if (binary) {
            for (int k = 0; k < nv; ++k) detail::append_scalar(&out, v[k], false);
            if (color) detail::append_scalar(&out, rgb, false);
        } else {
            for (int k = 0; k < nv; ++k) out += detail::format_float(v[k]) + ' ';
            if (color) out += std::to_string(rgb) + ' ';
            out.back() = '\n';
        }
    }
    return out;
}

void write_pcd(const std::filesystem::path& path, const PointCloud& cloud, bool binary) {
    write_file_atomic(path, format_pcd(cloud, binary, path.string()));
}

}  // namespace gmf::io
