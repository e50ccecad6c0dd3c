// tetstream — STL, OBJ and PLY surface readers; see surface_mesh.h.
#include "tetstream/stream/surface_mesh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <unordered_map>

#include "file_extension.h"
#include "tetstream/core/printable.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {
namespace {

[[noreturn]] void bad(const std::string& path, const std::string& where, const std::string& what) {
    throw FormatError(path + ": " + where + ": " + what);
}

std::string whole_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open");
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::array<float, 3> checked_point(const std::string& path, const std::string& where, const double xyz[3]) {
    std::array<float, 3> p;
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(xyz[a]) || std::fabs(xyz[a]) > 3.4e38) bad(path, where, "a coordinate is not a finite float");
        p[a] = static_cast<float>(xyz[a]);
    }
    return p;
}

std::string quoted(const std::string& text) {
    std::string q = "'";
    q += printable(text);
    q += '\'';
    return q;
}

/// A whole token as a number (strtod's syntax, nothing left over).
bool parse_number(const std::string& token, double& out) {
    if (token.empty()) return false;
    char* end = nullptr;
    out = std::strtod(token.c_str(), &end);
    return end == token.c_str() + token.size();
}

/// STL stores each triangle with its own three corners: weld equal
/// positions so the surface is one connected mesh.
SurfaceMesh weld(const std::vector<std::array<float, 3>>& corners) {
    struct Hash {
        std::size_t operator()(const std::array<float, 3>& p) const {
            std::uint32_t b[3];
            std::memcpy(b, p.data(), 12);
            return (std::size_t(b[0]) * 0x9e3779b1u) ^ (std::size_t(b[1]) * 0x85ebca6bu) ^ b[2];
        }
    };
    std::unordered_map<std::array<float, 3>, std::uint32_t, Hash> index;
    SurfaceMesh out;
    std::vector<std::uint32_t> remap(corners.size());
    for (std::size_t i = 0; i < corners.size(); ++i) {
        std::array<float, 3> p = corners[i];
        for (float& c : p)
            c = c == 0.f ? 0.f : c;  // -0 and +0 are one position
        auto [it, fresh] = index.try_emplace(p, static_cast<std::uint32_t>(out.points.size()));
        if (fresh) out.points.push_back(p);
        remap[i] = it->second;
    }
    for (std::size_t t = 0; t + 2 < corners.size(); t += 3)
        out.triangles.push_back({remap[t], remap[t + 1], remap[t + 2]});
    return out;
}

SurfaceMesh read_stl(const std::string& path) {
    const std::string data = whole_file(path);
    std::vector<std::array<float, 3>> corners;
    // Binary STL: 80-byte header, u32 count, 50 bytes a triangle. ASCII
    // files start with "solid" but so do some binary ones: trust the size.
    if (data.size() >= 84) {
        std::uint32_t n;
        std::memcpy(&n, data.data() + 80, 4);
        if (84 + 50 * std::uint64_t(n) == data.size()) {
            corners.reserve(3 * std::size_t(n));
            for (std::uint32_t t = 0; t < n; ++t)
                for (int k = 0; k < 3; ++k) {
                    float f[3];
                    std::memcpy(f, data.data() + 84 + 50 * std::size_t(t) + 12 * (k + 1), 12);
                    const double xyz[3] = {f[0], f[1], f[2]};
                    corners.push_back(checked_point(path, "byte " + std::to_string(84 + 50 * std::size_t(t)), xyz));
                }
            if (n == 0) bad(path, "file", "a binary STL with no triangles");
            return weld(corners);
        }
    }
    std::istringstream text(data);
    std::string line;
    std::size_t line_no = 0;
    while (std::getline(text, line)) {
        ++line_no;
        std::istringstream l(line);
        std::string word;
        if (!(l >> word) || word != "vertex") continue;
        std::string x, y, z, extra;
        double xyz[3];
        if (!(l >> x >> y >> z) || (l >> extra) || !parse_number(x, xyz[0]) || !parse_number(y, xyz[1]) ||
            !parse_number(z, xyz[2]))
            bad(path, "line " + std::to_string(line_no), "expected 'vertex x y z', got '" + printable(line) + "'");
        corners.push_back(checked_point(path, "line " + std::to_string(line_no), xyz));
    }
    if (corners.empty()) bad(path, "file", "no triangles (neither a binary STL of its size nor ASCII 'vertex' lines)");
    if (corners.size() % 3 != 0)
        bad(path, "file", std::to_string(corners.size()) + " vertex lines, not three to a facet");
    return weld(corners);
}

/// An OBJ vertex reference (1-based, negative from the end, '/' and what
/// follows ignored) as a 0-based index into the `count` points read so far.
bool obj_index(const std::string& token, std::size_t count, std::uint32_t& out) {
    const std::string head = token.substr(0, token.find('/'));
    long long i = 0;
    const auto [end, ec] = std::from_chars(head.data(), head.data() + head.size(), i);
    if (ec != std::errc() || end != head.data() + head.size() || i == 0) return false;
    const long long j = i < 0 ? static_cast<long long>(count) + i : i - 1;
    if (j < 0 || j >= static_cast<long long>(count)) return false;
    out = static_cast<std::uint32_t>(j);
    return true;
}

SurfaceMesh read_obj(const std::string& path) {
    std::istringstream in(whole_file(path));
    SurfaceMesh s;
    std::string line;
    std::size_t number = 0;
    while (std::getline(in, line)) {
        ++number;
        const std::string where = "line " + std::to_string(number);
        std::istringstream l(line);
        std::string tag;
        l >> tag;
        if (tag == "v") {
            std::string x, y, z;
            double xyz[3];
            if (!(l >> x >> y >> z) || !parse_number(x, xyz[0]) || !parse_number(y, xyz[1]) || !parse_number(z, xyz[2]))
                bad(path, where, "expected 'v x y z', got '" + printable(line) + "'");
            if (s.points.size() == 0xFFFFFFFFu) bad(path, where, "more than 2^32 - 1 vertices");
            s.points.push_back(checked_point(path, where, xyz));
        } else if (tag == "f") {
            std::vector<std::uint32_t> idx;
            std::string v;
            while (l >> v) {
                std::uint32_t i;
                if (!obj_index(v, s.points.size(), i))
                    bad(path, where,
                        "'" + printable(v) + "' is not a vertex of the " + std::to_string(s.points.size()) + " before it");
                idx.push_back(i);
            }
            if (idx.size() < 3) bad(path, where, "a face needs three vertices");
            for (std::size_t k = 1; k + 1 < idx.size(); ++k)  // fan
                s.triangles.push_back({idx[0], idx[k], idx[k + 1]});
        }
    }
    if (s.triangles.empty()) bad(path, "file", "no faces");
    return s;
}

// PLY: a text header of elements and their properties, then the body,
// the elements in header order, as text or little-endian binary.
struct PlyProperty {
    std::string name;
    std::string type;        ///< value type, or a list's item type
    std::string count_type;  ///< non-empty for a list
};
struct PlyElement {
    std::string name;
    std::uint64_t count = 0;
    std::vector<PlyProperty> properties;
};

int ply_type_size(const std::string& t) {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
    if (t == "double" || t == "float64") return 8;
    return 0;
}

class PlyBody {
public:
    PlyBody(const std::string& path, const std::string& data, std::size_t start, bool ascii)
        : path_(path), data_(data), pos_(start), ascii_(ascii) {}

    double value(const std::string& type) {
        return ascii_ ? text_value(type) : binary_value(type);
    }
    std::string where() const { return "byte " + std::to_string(pos_); }

private:
    double text_value(const std::string& type) {
        while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_])))
            ++pos_;
        const std::size_t start = pos_;
        while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_])))
            ++pos_;
        if (start == pos_) bad(path_, where(), "the body ends early (truncated?)");
        double v;
        const std::string token = data_.substr(start, pos_ - start);
        if (!parse_number(token, v)) bad(path_, where(), quoted(token) + " is not a number");
        if (type != "float" && type != "float32" && type != "double" && type != "float64" && v != std::floor(v))
            bad(path_, where(), quoted(token) + " is not a whole number (" + type + ")");
        return v;
    }
    double binary_value(const std::string& t) {
        const int n = ply_type_size(t);
        if (data_.size() - pos_ < std::size_t(n)) bad(path_, where(), "the body ends early (truncated?)");
        unsigned char b[8];
        std::memcpy(b, data_.data() + pos_, std::size_t(n));
        pos_ += std::size_t(n);
        if (t == "float" || t == "float32") {
            float f;
            std::memcpy(&f, b, 4);
            return f;
        }
        if (t == "double" || t == "float64") {
            double d;
            std::memcpy(&d, b, 8);
            return d;
        }
        const bool is_unsigned = t[0] == 'u';
        if (n == 1) return is_unsigned ? double(b[0]) : double(static_cast<signed char>(b[0]));
        if (n == 2) {
            std::uint16_t u;
            std::memcpy(&u, b, 2);
            return is_unsigned ? double(u) : double(static_cast<std::int16_t>(u));
        }
        std::uint32_t u;
        std::memcpy(&u, b, 4);
        return is_unsigned ? double(u) : double(static_cast<std::int32_t>(u));
    }

    const std::string& path_;
    const std::string& data_;
    std::size_t pos_;
    bool ascii_;
};

/// The header up to end_header; sets `body` to the offset after it.
std::vector<PlyElement> read_ply_header(const std::string& path, const std::string& data, std::string& format,
                                        std::size_t& body) {
    std::vector<PlyElement> elements;
    std::size_t pos = 0, line_no = 0;
    while (true) {
        const std::size_t eol = data.find('\n', pos);
        if (eol == std::string::npos) bad(path, "header", "no end_header line");
        std::string line = data.substr(pos, eol - pos);
        pos = eol + 1;
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const std::string where = "line " + std::to_string(line_no);
        std::istringstream l(line);
        std::string w;
        l >> w;
        if (line_no == 1) {
            if (w != "ply") bad(path, where, "not a PLY file (no 'ply' line)");
            continue;
        }
        if (w == "end_header") break;
        if (w == "format") {
            l >> format;
        } else if (w == "element") {
            PlyElement e;
            std::string count;
            if (!(l >> e.name >> count)) bad(path, where, "expected 'element NAME COUNT'");
            const auto [end, ec] = std::from_chars(count.data(), count.data() + count.size(), e.count);
            if (ec != std::errc() || end != count.data() + count.size() || e.count > data.size())
                bad(path, where, "element count '" + printable(count) + "' is not a whole number the file can hold");
            elements.push_back(std::move(e));
        } else if (w == "property") {
            if (elements.empty()) bad(path, where, "a property before any element");
            PlyProperty p;
            std::string type;
            l >> type;
            if (type == "list")
                l >> p.count_type >> p.type >> p.name;
            else
                l >> p.name, p.type = type;
            if (p.name.empty() || ply_type_size(p.type) == 0 || (type == "list" && ply_type_size(p.count_type) == 0))
                bad(path, where, "unknown property '" + printable(line) + "'");
            elements.back().properties.push_back(std::move(p));
        } else if (w != "comment" && w != "obj_info" && !w.empty()) {
            bad(path, where, "unknown header line '" + printable(line) + "'");
        }
    }
    if (format != "ascii" && format != "binary_little_endian")
        bad(path, "header", "format '" + printable(format) + "' is not supported (ascii, binary_little_endian)");
    body = pos;
    return elements;
}

/// One face's list, fanned into triangles; every index a point there.
void read_ply_face(PlyBody& in, const PlyProperty& p, std::uint64_t vertices, SurfaceMesh& s,
                   const std::string& path) {
    const std::string where = in.where();
    const double n = in.value(p.count_type);
    if (!(n >= 3 && n <= 1e6)) bad(path, where, "a face of " + std::to_string(n) + " vertices (3 to 10^6)");
    std::vector<std::uint32_t> idx(static_cast<std::size_t>(n));
    for (std::uint32_t& i : idx) {
        const double v = in.value(p.type);
        if (!(v >= 0 && v < double(vertices))) bad(path, in.where(), "vertex index " + std::to_string(v) + " out of range");
        i = static_cast<std::uint32_t>(v);
    }
    for (std::size_t k = 1; k + 1 < idx.size(); ++k)
        s.triangles.push_back({idx[0], idx[k], idx[k + 1]});
}

SurfaceMesh read_ply(const std::string& path) {
    const std::string data = whole_file(path);
    std::string format;
    std::size_t body = 0;
    const std::vector<PlyElement> elements = read_ply_header(path, data, format, body);
    PlyBody in(path, data, body, format == "ascii");
    SurfaceMesh s;
    std::uint64_t vertices = 0;
    for (const PlyElement& e : elements)
        if (e.name == "vertex") vertices = e.count;
    if (vertices > 0xFFFFFFFFull) bad(path, "header", "more than 2^32 - 1 vertices");
    for (const PlyElement& e : elements) {
        const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
        if (e.count > 0 && e.properties.empty()) bad(path, "header", "element '" + printable(e.name) + "' has no property");
        for (std::uint64_t i = 0; i < e.count; ++i) {
            double xyz[3] = {0, 0, 0};
            const std::string where = in.where();
            bool face_read = false;
            for (const PlyProperty& p : e.properties) {
                if (is_face && !p.count_type.empty() && !face_read) {
                    read_ply_face(in, p, vertices, s, path);
                    face_read = true;
                    continue;
                }
                const std::size_t items = p.count_type.empty() ? 1 : [&] {
                    const double n = in.value(p.count_type);
                    if (!(n >= 0 && n <= 1e6)) bad(path, in.where(), "a list of " + std::to_string(n) + " items");
                    return static_cast<std::size_t>(n);
                }();
                for (std::size_t k = 0; k < items; ++k) {
                    const double v = in.value(p.type);
                    if (is_vertex && p.count_type.empty() && p.name.size() == 1 && p.name[0] >= 'x' && p.name[0] <= 'z')
                        xyz[p.name[0] - 'x'] = v;
                }
            }
            if (is_vertex) s.points.push_back(checked_point(path, where, xyz));
        }
    }
    if (s.triangles.empty()) bad(path, "file", "no faces");
    return s;
}

}  // namespace

SurfaceMesh read_surface(const std::string& path) {
    const std::string ext = detail::lowercase_extension(path);
    if (ext == ".stl") return read_stl(path);
    if (ext == ".obj") return read_obj(path);
    if (ext == ".ply") return read_ply(path);
    throw FormatError(path + ": unknown surface format '" + printable(ext) + "' (.stl, .obj, .ply)");
}

SurfaceEdges count_unpaired_edges(const SurfaceMesh& surface) {
    std::vector<std::uint64_t> edges;
    edges.reserve(3 * surface.triangles.size());
    for (const auto& t : surface.triangles)
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = t[k], b = t[(k + 1) % 3];
            if (a == b || t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
            edges.push_back(std::uint64_t(std::min(a, b)) << 32 | std::max(a, b));
        }
    std::sort(edges.begin(), edges.end());
    SurfaceEdges out;
    for (std::size_t i = 0; i < edges.size();) {
        std::size_t j = i;
        while (j < edges.size() && edges[j] == edges[i])
            ++j;
        if (j - i == 1 && out.open++ == 0)
            out.first_open = {static_cast<std::uint32_t>(edges[i] >> 32), static_cast<std::uint32_t>(edges[i])};
        if (j - i > 2) ++out.non_manifold;
        i = j;
    }
    return out;
}

}  // namespace tetstream
