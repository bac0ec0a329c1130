// SPDX-License-Identifier: MIT
#include "gmf/io/npy.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/atomic_file.hpp"

namespace gmf::io {

namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr std::size_t kMagicLen = 6;
constexpr double kTwo53 = 9007199254740992.0;  // largest range of exactly representable integers

[[noreturn]] void fail(const std::string& name, const std::string& what) {
    throw FormatError(name + ": " + what);
}

bool is_integer_type(NpyDtype t) { return t != NpyDtype::Float32 && t != NpyDtype::Float64; }

template <typename T>
T load(const std::uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}

// ---- header dict ---------------------------------------------------------------------------
// The header is a Python literal written by numpy.lib.format (repr of a dict). The grammar
// accepted is exactly what NumPy writes and reads back: three keys, string / bool / int-tuple
// values, optional trailing commas, Python 2's 'L' suffix on shape entries.
class HeaderParser {
   public:
    HeaderParser(std::string_view s, const std::string& name) : s_(s), name_(name) {}

    struct Result {
        std::string descr;
        bool fortran = false;
        std::vector<std::size_t> shape;
    };

    Result parse() {
        Result r;
        bool have_descr = false, have_fortran = false, have_shape = false;
        ws();
        expect('{');
        for (;;) {
            ws();
            if (peek() == '}') {
                ++pos_;
                break;
            }
            const std::string key = string_literal();
            ws();
            expect(':');
            ws();
            if (key == "descr") {
                if (peek() == '[') {
                    bad("structured dtypes (a list of named fields in 'descr') are not supported; "
                        "save each field as its own array");
                }
                r.descr = string_literal();
                have_descr = true;
            } else if (key == "fortran_order") {
                r.fortran = boolean();
                have_fortran = true;
            } else if (key == "shape") {
                r.shape = tuple();
                have_shape = true;
            } else {
                bad("unexpected key '" + key + "' (a .npy header has descr, fortran_order, shape)");
            }
            ws();
            if (peek() == ',') {
                ++pos_;
            } else if (peek() != '}') {
                bad("expected ',' or '}'");
            }
        }
        ws();
        if (pos_ != s_.size()) bad("text after the closing '}'");
        if (!have_descr || !have_fortran || !have_shape) {
            std::string missing;
            if (!have_descr) missing += " descr";
            if (!have_fortran) missing += " fortran_order";
            if (!have_shape) missing += " shape";
            bad("missing key(s):" + missing);
        }
        return r;
    }

   private:
    [[noreturn]] void bad(const std::string& what) const {
        fail(name_, "npy header does not parse: " + what + " at offset " + std::to_string(pos_) +
                        " of \"" + std::string(s_) + "\"");
    }
    char peek() const { return pos_ < s_.size() ? s_[pos_] : '\0'; }
    void ws() {
        while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' ||
                                    s_[pos_] == '\r')) {
            ++pos_;
        }
    }
    void expect(char c) {
        if (peek() != c) bad(std::string("expected '") + c + "'");
        ++pos_;
    }
    std::string string_literal() {
        const char q = peek();
        if (q != '\'' && q != '"') bad("expected a quoted string");
        ++pos_;
        const std::size_t start = pos_;
        while (pos_ < s_.size() && s_[pos_] != q) {
            if (s_[pos_] == '\\') bad("escapes in strings are not supported");
            ++pos_;
        }
        if (pos_ >= s_.size()) bad("unterminated string");
        std::string out(s_.substr(start, pos_ - start));
        ++pos_;
        return out;
    }
    bool boolean() {
        if (s_.substr(pos_, 4) == "True") {
            pos_ += 4;
            return true;
        }
        if (s_.substr(pos_, 5) == "False") {
            pos_ += 5;
            return false;
        }
        bad("expected True or False");
    }
    std::vector<std::size_t> tuple() {
        expect('(');
        std::vector<std::size_t> out;
        for (;;) {
            ws();
            if (peek() == ')') {
                ++pos_;
                break;
            }
            if (peek() < '0' || peek() > '9') bad("expected a non-negative integer in shape");
            std::uint64_t v = 0;
            while (peek() >= '0' && peek() <= '9') {
                const unsigned d = unsigned(peek() - '0');
                if (v > (std::numeric_limits<std::uint64_t>::max() - d) / 10) bad("shape overflows");
                v = v * 10 + d;
                ++pos_;
            }
            if (peek() == 'L') ++pos_;
            out.push_back(static_cast<std::size_t>(v));
            ws();
            if (peek() == ',') {
                ++pos_;
            } else if (peek() != ')') {
                bad("expected ',' or ')' in shape");
            }
            if (out.size() > 64) bad("more than 64 dimensions");
        }
        // Python needs a trailing comma for a 1-tuple; "(5)" is the integer 5, not a shape.
        return out;
    }

    std::string_view s_;
    const std::string& name_;
    std::size_t pos_ = 0;
};

struct Descr {
    NpyDtype dtype;
    bool big_endian;
};

Descr parse_descr(const std::string& d, const std::string& name) {
    const auto refuse = [&](const std::string& why) { fail(name, "unsupported dtype '" + d + "': " + why); };
    std::size_t p = 0;
    char order = '=';
    if (!d.empty() && (d[0] == '<' || d[0] == '>' || d[0] == '|' || d[0] == '=')) order = d[p++];
    if (p >= d.size()) refuse("no type code");
    const char kind = d[p++];
    const std::string digits = d.substr(p);
    if (kind == 'O') {
        fail(name, "object array (dtype '" + d +
                       "') refused: its elements are pickled Python objects, which only Python "
                       "can rebuild and whose unpickling can run arbitrary code; save a numeric "
                       "array instead");
    }
    if (digits.empty() || digits.size() > 2 ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        refuse("not a '<kind><bytes>' type string");
    }
    const int bytes = std::stoi(digits);
    NpyDtype t{};
    switch (kind) {
        case 'b':
            if (bytes != 1) refuse("bool must be 1 byte");
            t = NpyDtype::Bool;
            break;
        case 'i':
        case 'u': {
            const bool u = kind == 'u';
            if (bytes == 1) t = u ? NpyDtype::UInt8 : NpyDtype::Int8;
            else if (bytes == 2) t = u ? NpyDtype::UInt16 : NpyDtype::Int16;
            else if (bytes == 4) t = u ? NpyDtype::UInt32 : NpyDtype::Int32;
            else if (bytes == 8) t = u ? NpyDtype::UInt64 : NpyDtype::Int64;
            else refuse("integers must be 1, 2, 4 or 8 bytes");
            break;
        }
        case 'f':
            if (bytes == 4) t = NpyDtype::Float32;
            else if (bytes == 8) t = NpyDtype::Float64;
            else refuse("only float32 and float64 are supported (float16 / longdouble are not)");
            break;
        case 'c': refuse("complex numbers are not supported"); break;
        case 'U':
        case 'S':
        case 'a': refuse("string arrays are not supported"); break;
        case 'V': refuse("raw void / structured records are not supported"); break;
        case 'M':
        case 'm': refuse("datetime / timedelta arrays are not supported"); break;
        default: refuse(std::string("unknown type code '") + kind + "'"); break;
    }
    if (order == '|' && bytes != 1) refuse("byte order '|' is only valid for 1-byte types");
    // '=' is "native" of the reader; gmf builds on little-endian machines only.
    return {t, order == '>' && bytes > 1};
}

std::string shape_text(const std::vector<std::size_t>& shape) {
    std::string s = "(";
    for (std::size_t k = 0; k < shape.size(); ++k) {
        if (k) s += ", ";
        s += std::to_string(shape[k]);
    }
    if (shape.size() == 1) s += ",";
    return s + ")";
}

const char* dtype_label(NpyDtype t) {
    switch (t) {
        case NpyDtype::Bool: return "bool";
        case NpyDtype::Int8: return "int8";
        case NpyDtype::Int16: return "int16";
        case NpyDtype::Int32: return "int32";
        case NpyDtype::Int64: return "int64";
        case NpyDtype::UInt8: return "uint8";
        case NpyDtype::UInt16: return "uint16";
        case NpyDtype::UInt32: return "uint32";
        case NpyDtype::UInt64: return "uint64";
        case NpyDtype::Float32: return "float32";
        case NpyDtype::Float64: return "float64";
    }
    return "?";
}

template <typename T>
NpyArray make_array(NpyDtype t, std::vector<std::size_t> shape, const std::vector<T>& values) {
    NpyArray a;
    a.name = "(in-memory array)";
    a.dtype = t;
    a.shape = std::move(shape);
    if (a.size() != values.size()) {
        throw InvalidArgument("NpyArray::from_values: shape " + a.shape_string() + " holds " +
                              std::to_string(a.size()) + " values, got " +
                              std::to_string(values.size()));
    }
    a.data.resize(values.size() * sizeof(T));
    if (!values.empty()) std::memcpy(a.data.data(), values.data(), a.data.size());
    return a;
}

// The dims after dropping leading length-1 axes, as rows x cols; throws for ranks that are not
// 1 or 2 after that.
std::pair<Eigen::Index, Eigen::Index> matrix_dims(const NpyArray& a, Eigen::Index cols) {
    std::size_t first = 0;
    while (a.ndim() - first > 2 && a.shape[first] == 1) ++first;
    const std::size_t rank = a.ndim() - first;
    if (rank != 1 && rank != 2) {
        fail(a.name, "array of shape " + a.shape_string() + " is not a matrix (expected 2-D" +
                         (cols >= 0 ? " with " + std::to_string(cols) + " columns" : "") + ")");
    }
    const auto r = static_cast<Eigen::Index>(a.shape[first]);
    const auto c = rank == 2 ? static_cast<Eigen::Index>(a.shape[first + 1]) : Eigen::Index(1);
    if (cols >= 0 && c != cols) {
        fail(a.name, "array of shape " + a.shape_string() + " has " + std::to_string(c) +
                         " columns, expected " + std::to_string(cols));
    }
    return {r, c};
}

}  // namespace

std::size_t npy_item_size(NpyDtype t) {
    switch (t) {
        case NpyDtype::Bool:
        case NpyDtype::Int8:
        case NpyDtype::UInt8: return 1;
        case NpyDtype::Int16:
        case NpyDtype::UInt16: return 2;
        case NpyDtype::Int32:
        case NpyDtype::UInt32:
        case NpyDtype::Float32: return 4;
        case NpyDtype::Int64:
        case NpyDtype::UInt64:
        case NpyDtype::Float64: return 8;
    }
    return 1;
}

std::string npy_descr(NpyDtype t) {
    switch (t) {
        case NpyDtype::Bool: return "|b1";
        case NpyDtype::Int8: return "|i1";
        case NpyDtype::UInt8: return "|u1";
        case NpyDtype::Int16: return "<i2";
        case NpyDtype::UInt16: return "<u2";
        case NpyDtype::Int32: return "<i4";
        case NpyDtype::UInt32: return "<u4";
        case NpyDtype::Float32: return "<f4";
        case NpyDtype::Int64: return "<i8";
        case NpyDtype::UInt64: return "<u8";
        case NpyDtype::Float64: return "<f8";
    }
    return "?";
}

std::size_t NpyArray::size() const {
    std::size_t n = 1;
    for (std::size_t d : shape) n *= d;
    return n;
}

std::string NpyArray::shape_string() const { return shape_text(shape); }

double NpyArray::value(std::size_t i) const {
    if (i >= size() || (i + 1) * npy_item_size(dtype) > data.size()) {
        throw InvalidArgument(name + ": element " + std::to_string(i) + " out of range (" +
                              std::to_string(size()) + " elements)");
    }
    const std::uint8_t* p = data.data() + i * npy_item_size(dtype);
    switch (dtype) {
        case NpyDtype::Bool: return *p ? 1.0 : 0.0;
        case NpyDtype::Int8: return load<std::int8_t>(p);
        case NpyDtype::UInt8: return *p;
        case NpyDtype::Int16: return load<std::int16_t>(p);
        case NpyDtype::UInt16: return load<std::uint16_t>(p);
        case NpyDtype::Int32: return load<std::int32_t>(p);
        case NpyDtype::UInt32: return load<std::uint32_t>(p);
        case NpyDtype::Float32: return load<float>(p);
        case NpyDtype::Float64: return load<double>(p);
        case NpyDtype::Int64: {
            const auto v = load<std::int64_t>(p);
            if (v > std::int64_t(kTwo53) || v < -std::int64_t(kTwo53)) {
                fail(name, "int64 element " + std::to_string(i) + " = " + std::to_string(v) +
                               " has no exact double");
            }
            return double(v);
        }
        case NpyDtype::UInt64: {
            const auto v = load<std::uint64_t>(p);
            if (v > std::uint64_t(kTwo53)) {
                fail(name, "uint64 element " + std::to_string(i) + " = " + std::to_string(v) +
                               " has no exact double");
            }
            return double(v);
        }
    }
    return 0.0;
}

std::vector<double> NpyArray::to_doubles() const {
    std::vector<double> out(size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = value(i);
    return out;
}

std::vector<std::int64_t> NpyArray::to_int64s() const {
    if (!is_integer_type(dtype)) {
        fail(name, std::string("expected an integer array, got ") + dtype_label(dtype) +
                       " of shape " + shape_string());
    }
    std::vector<std::int64_t> out(size());
    const std::size_t w = npy_item_size(dtype);
    for (std::size_t i = 0; i < out.size(); ++i) {
        const std::uint8_t* p = data.data() + i * w;
        switch (dtype) {
            case NpyDtype::Int64: out[i] = load<std::int64_t>(p); break;
            case NpyDtype::UInt64: {
                const auto v = load<std::uint64_t>(p);
                if (v > std::uint64_t(std::numeric_limits<std::int64_t>::max())) {
                    fail(name, "uint64 element " + std::to_string(i) + " = " + std::to_string(v) +
                                   " does not fit int64");
                }
                out[i] = std::int64_t(v);
                break;
            }
            default: out[i] = std::int64_t(value(i)); break;  // exact for every narrower type
        }
    }
    return out;
}

Eigen::MatrixXd NpyArray::to_matrix_d(Eigen::Index cols) const {
    const auto [r, c] = matrix_dims(*this, cols);
    Eigen::MatrixXd m(r, c);
    for (Eigen::Index i = 0; i < r; ++i) {
        for (Eigen::Index j = 0; j < c; ++j) m(i, j) = value(std::size_t(i * c + j));
    }
    return m;
}

Eigen::MatrixXf NpyArray::to_matrix_f(Eigen::Index cols) const {
    const auto [r, c] = matrix_dims(*this, cols);
    Eigen::MatrixXf m(r, c);
    for (Eigen::Index i = 0; i < r; ++i) {
        for (Eigen::Index j = 0; j < c; ++j) {
            const std::size_t k = std::size_t(i * c + j);
            if (dtype == NpyDtype::Float32) {
                m(i, j) = load<float>(data.data() + 4 * k);
                continue;
            }
            const double v = value(k);
            if (is_integer_type(dtype) && std::abs(v) > 16777216.0) {
                fail(name, std::string(dtype_label(dtype)) + " element " + std::to_string(k) +
                               " = " + std::to_string(std::int64_t(v)) + " has no exact float");
            }
            if (std::isfinite(v) && std::abs(v) > double(std::numeric_limits<float>::max())) {
                fail(name, "float64 element " + std::to_string(k) + " = " + std::to_string(v) +
                               " is beyond float32's range");
            }
            m(i, j) = static_cast<float>(v);
        }
    }
    return m;
}

double NpyArray::scalar() const {
    if (size() != 1) {
        fail(name, "expected a single value, got shape " + shape_string());
    }
    return value(0);
}

NpyArray NpyArray::from_matrix(const Eigen::MatrixXf& m) {
    std::vector<float> v(std::size_t(m.size()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
        for (Eigen::Index j = 0; j < m.cols(); ++j) v[std::size_t(i * m.cols() + j)] = m(i, j);
    }
    return from_values({std::size_t(m.rows()), std::size_t(m.cols())}, v);
}

NpyArray NpyArray::from_matrix(const Eigen::MatrixXd& m) {
    std::vector<double> v(std::size_t(m.size()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
        for (Eigen::Index j = 0; j < m.cols(); ++j) v[std::size_t(i * m.cols() + j)] = m(i, j);
    }
    return from_values({std::size_t(m.rows()), std::size_t(m.cols())}, v);
}

NpyArray NpyArray::from_values(std::vector<std::size_t> shape, const std::vector<float>& values) {
    return make_array(NpyDtype::Float32, std::move(shape), values);
}
NpyArray NpyArray::from_values(std::vector<std::size_t> shape, const std::vector<double>& values) {
    return make_array(NpyDtype::Float64, std::move(shape), values);
}
NpyArray NpyArray::from_values(std::vector<std::size_t> shape,
                               const std::vector<std::int32_t>& values) {
    return make_array(NpyDtype::Int32, std::move(shape), values);
}
NpyArray NpyArray::from_values(std::vector<std::size_t> shape,
                               const std::vector<std::int64_t>& values) {
    return make_array(NpyDtype::Int64, std::move(shape), values);
}
NpyArray NpyArray::from_values(std::vector<std::size_t> shape,
                               const std::vector<std::uint8_t>& values) {
    return make_array(NpyDtype::UInt8, std::move(shape), values);
}

NpyArray parse_npy(std::string_view bytes, const std::string& name) {
    if (bytes.size() < kMagicLen || bytes.substr(0, kMagicLen) != std::string_view(kMagic, 6)) {
        fail(name, "not a .npy file (no \\x93NUMPY magic)");
    }
    if (bytes.size() < kMagicLen + 2) fail(name, "truncated .npy header (no version)");
    const auto major = static_cast<unsigned char>(bytes[6]);
    const auto minor = static_cast<unsigned char>(bytes[7]);
    if ((major != 1 && major != 2 && major != 3) || minor != 0) {
        fail(name, "unsupported .npy version " + std::to_string(major) + "." +
                       std::to_string(minor) + " (1.0, 2.0 and 3.0 are known)");
    }
    const std::size_t len_bytes = major == 1 ? 2 : 4;
    const std::size_t prefix = kMagicLen + 2 + len_bytes;
    if (bytes.size() < prefix) fail(name, "truncated .npy header (no header length)");
    std::size_t header_len = 0;
    for (std::size_t k = 0; k < len_bytes; ++k) {
        header_len |= std::size_t(static_cast<unsigned char>(bytes[8 + k])) << (8 * k);
    }
    if (bytes.size() - prefix < header_len) {
        fail(name, "truncated .npy header: it claims " + std::to_string(header_len) +
                       " bytes, the file has " + std::to_string(bytes.size() - prefix) +
                       " after the prefix");
    }
    // Version 3.0 only allows UTF-8 in the header (field names); the keys we accept are ASCII.
    const HeaderParser::Result h =
        HeaderParser(bytes.substr(prefix, header_len), name).parse();
    const Descr d = parse_descr(h.descr, name);

    NpyArray a;
    a.name = name;
    a.dtype = d.dtype;
    a.shape = h.shape;
    const std::size_t w = npy_item_size(a.dtype);
    const std::size_t available = bytes.size() - prefix - header_len;
    // Checked product: a header claiming 2^70 bytes is refused without overflowing or allocating.
    std::size_t count = 1, nbytes = 0;
    bool overflow = false;
    for (std::size_t dim : a.shape) overflow |= __builtin_mul_overflow(count, dim, &count);
    overflow |= __builtin_mul_overflow(count, w, &nbytes);
    if (std::find(a.shape.begin(), a.shape.end(), std::size_t(0)) != a.shape.end()) {
        count = nbytes = 0;
        overflow = false;
    }
    if (overflow || nbytes != available) {
        fail(name, "data size does not match the shape: header says " + a.shape_string() + " " +
                       h.descr + (overflow ? " (over 2^64 bytes)" : " = " + std::to_string(nbytes) + " bytes") +
                       ", the file has " + std::to_string(available) + " bytes of data");
    }
    const auto* src = reinterpret_cast<const std::uint8_t*>(bytes.data() + prefix + header_len);
    a.data.assign(src, src + available);
    if (d.big_endian) {
        for (std::size_t i = 0; i < count; ++i) std::reverse(&a.data[i * w], &a.data[i * w] + w);
    }
    if (a.dtype == NpyDtype::Bool) {
        for (auto& b : a.data) b = b ? 1 : 0;
    }
    if (h.fortran && a.ndim() >= 2 && count > 0) {
        // Element with C-order multi-index (i0..in-1) sits at sum(i_k * f_k) in the file, with
        // f_0 = 1 and f_k = f_{k-1} * shape_{k-1}.
        const std::size_t n = a.ndim();
        std::vector<std::size_t> fstride(n, 1), idx(n, 0);
        for (std::size_t k = 1; k < n; ++k) fstride[k] = fstride[k - 1] * a.shape[k - 1];
        std::vector<std::uint8_t> c_order(a.data.size());
        std::size_t off = 0;
        for (std::size_t i = 0; i < count; ++i) {
            std::memcpy(&c_order[i * w], &a.data[off * w], w);
            for (std::size_t k = n; k-- > 0;) {  // odometer over the C index, last axis fastest
                ++idx[k];
                off += fstride[k];
                if (idx[k] < a.shape[k]) break;
                off -= fstride[k] * idx[k];
                idx[k] = 0;
            }
        }
        a.data.swap(c_order);
    }
    return a;
}

NpyArray read_npy(const std::filesystem::path& path) {
    return parse_npy(MappedFile(path).bytes(), path.string());
}

std::string format_npy(const NpyArray& a) {
    if (a.data.size() != a.size() * npy_item_size(a.dtype)) {
        throw InvalidArgument("format_npy: " + a.name + ": " +
                              std::to_string(a.data.size()) + " data bytes for shape " +
                              a.shape_string() + " of " + dtype_label(a.dtype));
    }
    std::string dict = "{'descr': '" + npy_descr(a.dtype) +
                       "', 'fortran_order': False, 'shape': " + a.shape_string() + ", }";
    const bool v2 = dict.size() + 1 + 10 > 65535;
    const std::size_t prefix = v2 ? 12 : 10;
    const std::size_t total = (prefix + dict.size() + 1 + 63) / 64 * 64;
    dict.append(total - prefix - dict.size() - 1, ' ');
    dict += '\n';
    std::string out(kMagic, kMagicLen);
    out += char(v2 ? 2 : 1);
    out += char(0);
    const std::size_t hl = dict.size();
    for (std::size_t k = 0; k < (v2 ? 4u : 2u); ++k) out += char((hl >> (8 * k)) & 0xFF);
    out += dict;
    out.append(reinterpret_cast<const char*>(a.data.data()), a.data.size());
    return out;
}

void write_npy(const std::filesystem::path& path, const NpyArray& a) {
    write_file_atomic(path, format_npy(a));
}

}  // namespace gmf::io
