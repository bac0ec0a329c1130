// SPDX-License-Identifier: MIT
#include "gmf/io/ply.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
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

using detail::ScalarType;

struct Property {
    std::string name;
    ScalarType type = ScalarType::kFloat32;  // item type for lists
    bool is_list = false;
    ScalarType count_type = ScalarType::kUInt8;
};

struct Element {
    std::string name;
    std::uint64_t count = 0;
    std::vector<Property> props;
    int line = 0;
};

struct Header {
    PlyFormat format = PlyFormat::kAscii;
    std::vector<Element> elements;
    std::size_t body_offset = 0;
    int end_line = 0;  // the line of end_header
};

bool parse_type(std::string_view s, ScalarType* t) {
    struct Entry {
        const char* a;
        const char* b;
        ScalarType t;
    };
    static const Entry kTypes[] = {
        {"char", "int8", ScalarType::kInt8},        {"uchar", "uint8", ScalarType::kUInt8},
        {"short", "int16", ScalarType::kInt16},     {"ushort", "uint16", ScalarType::kUInt16},
        {"int", "int32", ScalarType::kInt32},       {"uint", "uint32", ScalarType::kUInt32},
        {"float", "float32", ScalarType::kFloat32}, {"double", "float64", ScalarType::kFloat64}};
    for (const Entry& e : kTypes) {
        if (s == e.a || s == e.b) {
            *t = e.t;
            return true;
        }
    }
    return false;
}

Header parse_header(std::string_view bytes, const std::string& name) {
    using detail::fail;
    using detail::quote;
    detail::LineCursor cur(bytes);
    std::string_view line;
    if (!cur.next(&line) || detail::trim(line) != "ply") {
        fail(name, 1, "not a PLY file (the first line must be 'ply')");
    }
    Header h;
    bool have_format = false;
    // Hashed, so that a hostile header of 10^5 names costs no 10^10 comparisons.
    std::unordered_set<std::string> element_names, property_names;  // of the current element
    for (;;) {
        if (!cur.next(&line)) fail(name, cur.line_number(), "missing end_header");
        const int ln = cur.line_number();
        // Real headers are a few hundred bytes; a file of blank lines is not read to its end.
        if (cur.offset() > detail::kMaxLineBytes) {
            fail(name, ln, "no end_header in the first 1 MiB (not a PLY header)");
        }
        const auto f = detail::split_fields(line);
        if (f.empty()) continue;
        const std::string_view key = f[0];
        if (key == "comment" || key == "obj_info") continue;
        if (key == "end_header") {
            if (f.size() != 1) fail(name, ln, "unexpected text after end_header");
            break;
        }
        if (key == "format") {
            if (have_format) fail(name, ln, "second format line");
            if (f.size() != 3) fail(name, ln, "expected 'format <type> 1.0'");
            if (f[1] == "ascii") {
                h.format = PlyFormat::kAscii;
            } else if (f[1] == "binary_little_endian") {
                h.format = PlyFormat::kBinaryLittleEndian;
            } else if (f[1] == "binary_big_endian") {
                h.format = PlyFormat::kBinaryBigEndian;
            } else {
                fail(name, ln,
                     "unknown format " + quote(f[1]) +
                         " (expected ascii, binary_little_endian or binary_big_endian)");
            }
            if (f[2] != "1.0") fail(name, ln, "unsupported PLY version " + quote(f[2]));
            have_format = true;
        } else if (key == "element") {
            Element e;
            if (f.size() != 3 || !detail::parse_uint64(f[2], &e.count)) {
                fail(name, ln, "expected 'element <name> <count>'");
            }
            e.name = std::string(f[1]);
            e.line = ln;
            if (!element_names.insert(e.name).second) {
                fail(name, ln, "second element " + quote(e.name));
            }
            property_names.clear();
            h.elements.push_back(std::move(e));
        } else if (key == "property") {
            if (h.elements.empty()) fail(name, ln, "property before any element");
            Property p;
            if (f.size() == 5 && f[1] == "list") {
                p.is_list = true;
                if (!parse_type(f[2], &p.count_type) || detail::is_float_type(p.count_type)) {
                    fail(name, ln, "list count type must be an integer type, got " + quote(f[2]));
                }
                if (!parse_type(f[3], &p.type)) fail(name, ln, "unknown type " + quote(f[3]));
                p.name = std::string(f[4]);
            } else if (f.size() == 3) {
                if (!parse_type(f[1], &p.type)) fail(name, ln, "unknown type " + quote(f[1]));
                p.name = std::string(f[2]);
            } else {
                fail(name, ln, "expected 'property <type> <name>' or 'property list ...'");
            }
            if (!property_names.insert(p.name).second) {
                fail(name, ln, "second property " + quote(p.name));
            }
            h.elements.back().props.push_back(std::move(p));
        } else {
            fail(name, ln, "unknown header keyword " + quote(key) + " (expected end_header)");
        }
    }
    if (!have_format) fail(name, cur.line_number(), "no format line before end_header");
    h.body_offset = cur.offset();
    h.end_line = cur.line_number();
    for (const Element& e : h.elements) {
        if (e.count > 0 && e.props.empty()) {
            fail(name, e.line, "element " + quote(e.name) + " has rows but no properties");
        }
    }
    return h;
}

// Where each vertex property goes: slots 0-2 xyz, 3-5 rgb, 6-8 normal, -1 skipped.
enum Slot { kX, kY, kZ, kR, kG, kB, kNx, kNy, kNz, kNumSlots };

int slot_of(const std::string& n) {
    static const char* const kNames[kNumSlots][2] = {{"x", nullptr},
                                                     {"y", nullptr},
                                                     {"z", nullptr},
                                                     {"red", "diffuse_red"},
                                                     {"green", "diffuse_green"},
                                                     {"blue", "diffuse_blue"},
                                                     {"nx", "normal_x"},
                                                     {"ny", "normal_y"},
                                                     {"nz", "normal_z"}};
    for (int s = 0; s < kNumSlots; ++s) {
        if (n == kNames[s][0] || (kNames[s][1] && n == kNames[s][1])) return s;
    }
    return -1;
}

// The vertex layout and how colours scale.
struct VertexPlan {
    std::vector<int> slot;  // per property
    bool has_color = false;
    bool has_normal = false;
    double color_divisor[3] = {1, 1, 1};  // integer channels: their full scale
};

VertexPlan plan_vertex(const Element& e, const std::string& name) {
    using detail::quote;
    VertexPlan plan;
    int seen[kNumSlots] = {};
    for (const Property& p : e.props) {
        const int s = slot_of(p.name);
        plan.slot.push_back(s);
        if (s < 0) continue;
        if (seen[s]) detail::fail(name, e.line, "vertex has two properties for " + quote(p.name));
        seen[s] = 1;
        if (p.is_list)
            detail::fail(name, e.line, "vertex property " + quote(p.name) + " is a list");
        if (s >= kR && s <= kB) {
            if (p.type == ScalarType::kUInt8) {
                plan.color_divisor[s - kR] = 255.0;
            } else if (p.type == ScalarType::kUInt16) {
                plan.color_divisor[s - kR] = 65535.0;
            } else if (!detail::is_float_type(p.type)) {
                detail::fail(
                    name, e.line,
                    "colour property " + quote(p.name) + " must be uchar, ushort, float or double");
            }
        }
    }
    if (!seen[kX] || !seen[kY] || !seen[kZ]) {
        detail::fail(name, e.line, "vertex element lacks x, y or z");
    }
    const int nc = seen[kR] + seen[kG] + seen[kB];
    const int nn = seen[kNx] + seen[kNy] + seen[kNz];
    if (nc != 0 && nc != 3) detail::fail(name, e.line, "vertex has only some of red/green/blue");
    if (nn != 0 && nn != 3) detail::fail(name, e.line, "vertex has only some of nx/ny/nz");
    plan.has_color = nc == 3;
    plan.has_normal = nn == 3;
    return plan;
}

// Reads the values of one row, either from text tokens or from bytes.
class BodyReader {
   public:
    BodyReader(std::string_view body, PlyFormat format, const std::string& name, int first_line)
        : body_(body), format_(format), name_(name), line_(first_line) {}

    std::size_t remaining() const { return body_.size() - pos_; }

    // One scalar of `type` (for ascii: one number token).
    double scalar(ScalarType type, const Element& e, std::uint64_t row, const Property& p) {
        if (format_ == PlyFormat::kAscii) {
            // A float property holds a float, whatever digits the text spells.
            const double v = ascii_number(e, row, p);
            return type == ScalarType::kFloat32 ? detail::round_to_float32(v) : v;
        }
        const std::size_t size = detail::scalar_size(type);
        if (remaining() < size) truncated(e, row, p);
        const double v =
            detail::load_scalar(body_.data() + pos_, type, format_ == PlyFormat::kBinaryBigEndian);
        pos_ += size;
        return v;
    }

    // Skips a list; its count must be a non-negative integer that the rest of the file can hold.
    void skip_list(const Element& e, std::uint64_t row, const Property& p) {
        const double c = scalar(p.count_type, e, row, p);
        if (!(c >= 0.0) || c != std::floor(c) || c > double(remaining())) {
            if (c >= 0.0 && c == std::floor(c)) truncated(e, row, p);
            fail_here(e, row, p, "bad list length " + detail::format_double(c));
        }
        const auto n = static_cast<std::uint64_t>(c);
        for (std::uint64_t k = 0; k < n; ++k) scalar(p.type, e, row, p);
    }

    // After the last element: only blanks (ascii) or nothing (binary) may follow.
    void expect_end() {
        if (format_ == PlyFormat::kAscii) {
            std::string_view tok;
            if (next_token(&tok)) {
                detail::fail(name_, line_,
                             "unexpected data after the last element: " + detail::quote(tok));
            }
        } else if (remaining() != 0) {
            detail::fail(name_, 0,
                         std::to_string(remaining()) +
                             " bytes after the last element (the header counts do not "
                             "match the body)");
        }
    }

    [[noreturn]] void fail_here(const Element& e, std::uint64_t row, const Property& p,
                                const std::string& what) const {
        detail::fail(name_, format_ == PlyFormat::kAscii ? line_ : 0,
                     e.name + " " + std::to_string(row) + ", property " + p.name + ": " + what);
    }

   private:
    [[noreturn]] void truncated(const Element& e, std::uint64_t row, const Property& p) const {
        fail_here(e, row, p, "truncated (the file ends inside the body)");
    }

    bool next_token(std::string_view* tok) {
        while (pos_ < body_.size() && detail::is_space(body_[pos_])) {
            if (body_[pos_] == '\n') line_ = detail::add_lines(line_, 1);
            ++pos_;
        }
        if (pos_ >= body_.size()) return false;
        const std::size_t start = pos_;
        // No number is 1 KiB long; a longer token is cut there and fails as "not a number", so a
        // body of binary garbage is not scanned to its end for a separator.
        constexpr std::size_t kMaxToken = 1024;
        while (pos_ < body_.size() && !detail::is_space(body_[pos_]) && pos_ - start < kMaxToken) {
            ++pos_;
        }
        *tok = body_.substr(start, pos_ - start);
        return true;
    }

    double ascii_number(const Element& e, std::uint64_t row, const Property& p) {
        std::string_view tok;
        if (!next_token(&tok)) truncated(e, row, p);
        double v = 0.0;
        if (!detail::parse_double(tok, &v))
            fail_here(e, row, p, "not a number: " + detail::quote(tok));
        return v;
    }

    std::string_view body_;
    std::size_t pos_ = 0;
    PlyFormat format_;
    const std::string& name_;
    int line_;
};

// The fewest bytes a row can take, so that counts can be checked against the file size before
// anything is allocated. Ascii: one byte, since the bound only has to stop hostile counts; a merely
// truncated body is reported by the parser with its row and property.
std::uint64_t min_row_bytes(const Element& e, PlyFormat format) {
    if (format == PlyFormat::kAscii) return 1;
    std::uint64_t n = 0;
    for (const Property& p : e.props) {
        n += detail::scalar_size(p.is_list ? p.count_type : p.type);
    }
    return n;
}

}  // namespace

PointCloud parse_ply(std::string_view bytes, const std::string& name) {
    const Header h = parse_header(bytes, name);
    const Element* vertex = nullptr;
    for (const Element& e : h.elements) {
        if (e.name == "vertex") vertex = &e;
    }
    if (!vertex) detail::fail(name, 0, "no 'vertex' element in the header");
    const VertexPlan plan = plan_vertex(*vertex, name);

    BodyReader in(bytes.substr(h.body_offset), h.format, name, detail::add_lines(h.end_line, 1));
    PointCloud cloud;
    for (const Element& e : h.elements) {
        // +1: the last ascii value needs no separator.
        const std::uint64_t min_row = min_row_bytes(e, h.format);
        if (e.count > 0 && e.count > (in.remaining() + 1) / min_row) {
            detail::fail(name, e.line,
                         "element " + e.name + " declares " + std::to_string(e.count) +
                             " rows, more than the " + std::to_string(in.remaining()) +
                             " bytes after the header can hold (truncated or corrupt)");
        }
        const bool is_vertex = &e == vertex;
        if (is_vertex) {
            // An ascii row needs a token and a separator per property, so a count beyond that
            // bound is a truncated file (reported at the row where it ends) and must not size the
            // allocation: that would be up to 72 bytes per byte of a hostile file.
            const std::uint64_t reserve =
                h.format == PlyFormat::kAscii
                    ? std::min<std::uint64_t>(e.count, (in.remaining() + 1) / (2 * e.props.size()))
                    : e.count;
            cloud.points.reserve(reserve);
            if (plan.has_color) cloud.colors.reserve(reserve);
            if (plan.has_normal) cloud.normals.reserve(reserve);
        }
        for (std::uint64_t row = 0; row < e.count; ++row) {
            double v[kNumSlots] = {};
            for (std::size_t k = 0; k < e.props.size(); ++k) {
                const Property& p = e.props[k];
                if (p.is_list) {
                    in.skip_list(e, row, p);
                    continue;
                }
                const double value = in.scalar(p.type, e, row, p);
                if (!is_vertex) continue;
                const int s = plan.slot[k];
                if (s < 0) continue;
                if ((s <= kZ || s >= kNx) && !std::isfinite(value)) {
                    in.fail_here(e, row, p, "non-finite value " + detail::format_double(value));
                }
                if (s >= kR && s <= kB) {
                    const double c = value / plan.color_divisor[s - kR];
                    if (!(c >= 0.0 && c <= 1.0)) {
                        in.fail_here(e, row, p,
                                     "colour " + detail::format_double(value) + " outside [0, 1]");
                    }
                    v[s] = c;
                } else {
                    v[s] = value;
                }
            }
            if (!is_vertex) continue;
            cloud.points.emplace_back(v[kX], v[kY], v[kZ]);
            if (plan.has_color) cloud.colors.emplace_back(v[kR], v[kG], v[kB]);
            if (plan.has_normal) cloud.normals.emplace_back(v[kNx], v[kNy], v[kNz]);
        }
    }
    in.expect_end();
    return cloud;
}

PointCloud read_ply(const std::filesystem::path& path) {
    return parse_ply(MappedFile(path).bytes(), path.string());
}

std::string format_ply(const PointCloud& cloud, PlyFormat format, bool as_double,
                       const std::string& name) {
    detail::check_cloud_for_writing(cloud, name, !as_double);
    const bool color = cloud.has_colors();
    const bool normal = cloud.has_normals();
    const char* ctype = as_double ? "double" : "float";
    std::string out = "ply\nformat ";
    out += format == PlyFormat::kAscii                ? "ascii"
           : format == PlyFormat::kBinaryLittleEndian ? "binary_little_endian"
                                                      : "binary_big_endian";
    out += " 1.0\ncomment written by gmf\nelement vertex " + std::to_string(cloud.size()) + "\n";
    for (const char* c : {"x", "y", "z"}) out += std::string("property ") + ctype + " " + c + "\n";
    if (normal) out += "property float nx\nproperty float ny\nproperty float nz\n";
    if (color) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    out += "end_header\n";

    const bool big = format == PlyFormat::kBinaryBigEndian;
    out.reserve(out.size() +
                cloud.size() * ((as_double ? 24 : 12) + (normal ? 12 : 0) + (color ? 3 : 0)));
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3d& p = cloud.points[i];
        if (format == PlyFormat::kAscii) {
            for (int k = 0; k < 3; ++k) {
                out += as_double ? detail::format_double(p[k])
                                 : detail::format_float(static_cast<float>(p[k]));
                out += ' ';
            }
            if (normal) {
                for (int k = 0; k < 3; ++k) {
                    out += detail::format_float(static_cast<float>(cloud.normals[i][k]));
                    out += ' ';
                }
            }
            if (color) {
                for (int k = 0; k < 3; ++k) {
                    out += std::to_string(detail::color_to_u8(cloud.colors[i][k]));
                    out += ' ';
                }
            }
            out.back() = '\n';
            continue;
        }
        for (int k = 0; k < 3; ++k) {
            if (as_double) {
                detail::append_scalar(&out, p[k], big);
            } else {
                detail::append_scalar(&out, static_cast<float>(p[k]), big);
            }
        }
        if (normal) {
            for (int k = 0; k < 3; ++k) {
                detail::append_scalar(&out, static_cast<float>(cloud.normals[i][k]), big);
            }
        }
        if (color) {
            for (int k = 0; k < 3; ++k)
                out += static_cast<char>(detail::color_to_u8(cloud.colors[i][k]));
        }
    }
    return out;
}

void write_ply(const std::filesystem::path& path, const PointCloud& cloud, PlyFormat format,
               bool as_double) {
    write_file_atomic(path, format_ply(cloud, format, as_double, path.string()));
}

}  // namespace gmf::io
