// tetstream refine-surface: the triangle rule over a surface file, and the
// surface writers (surface_refine.h).
#include "tetstream/stream/surface_refine.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "file_extension.h"
#include "little_endian.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/printable.h"
#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/refine_job.h"
#include "tetstream/stream/tets_file.h"
#include "xml_text.h"

namespace tetstream {
namespace detail {

void check_surface_triangles(const SurfaceMesh& surface, const std::string& name) {
    for (std::size_t t = 0; t < surface.triangles.size(); ++t) {
        const auto& tri = surface.triangles[t];
        Vec3 p[3];
        for (int k = 0; k < 3; ++k)
            p[k] = {surface.points[tri[k]][0], surface.points[tri[k]][1], surface.points[tri[k]][2]};
        if (triangle_area(p[0], p[1], p[2]) > 0.0) continue;
        throw RefineError(printable(name) + ": triangle " + std::to_string(t) + " (points " + std::to_string(tri[0]) +
                          ", " + std::to_string(tri[1]) + ", " + std::to_string(tri[2]) +
                          ") has zero area: its neighbours would split edges it cannot; remove it first");
    }
}

RefinedSurface merge_surface_blocks(std::vector<SurfaceBlock>& blocks, std::uint32_t attribute_count) {
    RefinedSurface out;
    out.attribute_count = attribute_count;
    KeyIndex index;
    std::vector<std::uint32_t> global;
    for (SurfaceBlock& b : blocks) {
        global.resize(b.points.size());
        for (std::size_t i = 0; i < b.points.size(); ++i) {
            const Vertex& v = b.points[i];
            bool fresh = false;
            global[i] = index.find_or_add(v.key, static_cast<std::uint32_t>(out.points.size()), fresh);
            if (!fresh) continue;
            out.points.push_back(v.position);
            out.levels.push_back(v.level);
            out.attributes.insert(out.attributes.end(), v.attributes.begin(), v.attributes.begin() + attribute_count);
        }
        for (const auto& t : b.triangles)
            out.triangles.push_back({global[t[0]], global[t[1]], global[t[2]]});
        b = SurfaceBlock{};
    }
    return out;
}

}  // namespace detail

namespace {

/// An attribute's name in a PLY header, which a space would end: letters,
/// digits, '_' and '.', others as '_'.
std::string ply_name(const std::string& name, std::uint32_t a) {
    if (name.empty()) return "attribute" + std::to_string(a);
    std::string out = name;
    for (char& c : out)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '.') c = '_';
    return out;
}

/// Values gathered into 1 MiB writes: a call to the file a value costs
/// more than the value.
class ValueWriter {
public:
    explicit ValueWriter(AtomicOutputFile& out) : out_(out) {}
    template <class T>
    void operator()(T v) {
        if (used_ + sizeof(T) > sizeof buffer_) flush();
        detail::put(buffer_ + used_, v);
        used_ += sizeof(T);
    }
    void text(const std::string& s) {
        flush();
        out_.write(s.data(), s.size());
    }
    /// Call before the file is committed.
    void flush() {
        out_.write(buffer_, used_);
        used_ = 0;
    }

private:
    AtomicOutputFile& out_;
    unsigned char buffer_[1 << 20];
    std::size_t used_ = 0;
};

void write_stl(ValueWriter& put_value, const RefinedSurface& s) {
    char header[80] = {};
    std::snprintf(header, sizeof header, "tetstream refine-surface, %zu triangles", s.triangles.size());
    put_value.text(std::string(header, sizeof header));
    put_value(static_cast<std::uint32_t>(s.triangles.size()));
    for (const auto& t : s.triangles) {
        const Vec3& a = s.points[t[0]];
        const Vec3& b = s.points[t[1]];
        const Vec3& c = s.points[t[2]];
        Vec3 n = cross(sub(b, a), sub(c, a));
        const double length = norm(n);
        for (double& x : n)
            x = length > 0 ? x / length : 0.0;
        for (const Vec3* p : {static_cast<const Vec3*>(&n), &a, &b, &c})
            for (int k = 0; k < 3; ++k)
                put_value(static_cast<float>((*p)[k]));
        put_value(std::uint16_t(0));
    }
}

void write_obj(AtomicOutputFile& out, const RefinedSurface& s, const std::string& generator) {
    std::FILE* f = out.stream();
    std::fprintf(f, "# %s\n# %zu points, %zu triangles\n", printable(generator).c_str(), s.points.size(),
                 s.triangles.size());
    for (const Vec3& p : s.points)
        std::fprintf(f, "v %.17g %.17g %.17g\n", p[0], p[1], p[2]);
    for (const auto& t : s.triangles)
        std::fprintf(f, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1);
}

void write_ply(ValueWriter& put_value, const RefinedSurface& s, const std::vector<std::string>& names,
               const std::string& generator) {
    std::string header = "ply\nformat binary_little_endian 1.0\ncomment " + printable(generator) + "\nelement vertex " +
                         std::to_string(s.points.size()) +
                         "\nproperty double x\nproperty double y\nproperty double z\nproperty uint level\n";
    for (std::uint32_t a = 0; a < s.attribute_count; ++a)
        header += "property double " + ply_name(names[a], a) + "\n";
    header += "element face " + std::to_string(s.triangles.size()) +
              "\nproperty list uchar uint vertex_indices\nend_header\n";
    put_value.text(header);
    for (std::size_t i = 0; i < s.points.size(); ++i) {
        for (int k = 0; k < 3; ++k)
            put_value(s.points[i][k]);
        put_value(s.levels[i]);
        for (std::uint32_t a = 0; a < s.attribute_count; ++a)
            put_value(s.attributes[i * s.attribute_count + a]);
    }
    for (const auto& t : s.triangles) {
        put_value(std::uint8_t(3));
        for (const std::uint32_t v : t)
            put_value(v);
    }
}

/// VTK XML PolyData, one piece, every array raw in the appended block
/// (UInt64 sizes): points, the triangles' connectivity and offsets, the
/// levels and the attributes.
void write_vtp(ValueWriter& put_value, const RefinedSurface& s, const std::vector<std::string>& names) {
    const std::uint64_t np = s.points.size(), nt = s.triangles.size();
    std::uint64_t offset = 0;
    std::string xml =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
        "header_type=\"UInt64\">\n<PolyData>\n<Piece NumberOfPoints=\"" +
        std::to_string(np) + "\" NumberOfPolys=\"" + std::to_string(nt) + "\">\n";
    const auto array = [&](const std::string& type, const std::string& name, int components, std::uint64_t bytes) {
        xml += "<DataArray type=\"" + type + "\" Name=\"" + name + "\" NumberOfComponents=\"" +
               std::to_string(components) + "\" format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
        offset += 8 + bytes;
    };
    xml += "<PointData>\n";
    array("UInt32", "level", 1, 4 * np);
    for (std::uint32_t a = 0; a < s.attribute_count; ++a)
        array("Float64", names[a].empty() ? "attribute" + std::to_string(a) : detail::xml_attribute(names[a]), 1,
              8 * np);
    xml += "</PointData>\n<Points>\n";
    array("Float64", "Points", 3, 24 * np);
    xml += "</Points>\n<Polys>\n";
    array("Int64", "connectivity", 1, 24 * nt);
    array("Int64", "offsets", 1, 8 * nt);
    xml += "</Polys>\n</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
    put_value.text(xml);
    put_value(4 * np);
    for (const std::uint32_t l : s.levels)
        put_value(l);
    for (std::uint32_t a = 0; a < s.attribute_count; ++a) {
        put_value(8 * np);
        for (std::uint64_t i = 0; i < np; ++i)
            put_value(s.attributes[i * s.attribute_count + a]);
    }
    put_value(24 * np);
    for (const Vec3& p : s.points)
        for (const double x : p)
            put_value(x);
    put_value(24 * nt);
    for (const auto& t : s.triangles)
        for (const std::uint32_t v : t)
            put_value(static_cast<std::int64_t>(v));
    put_value(8 * nt);
    for (std::uint64_t t = 1; t <= nt; ++t)
        put_value(static_cast<std::int64_t>(3 * t));
    put_value.text("\n</AppendedData>\n</VTKFile>\n");
}

}  // namespace

const char* surface_formats() {
    return ".stl, .obj, .ply or .vtp";
}

bool is_surface_format(const std::string& path) {
    const std::string ext = detail::lowercase_extension(path);
    return ext == ".stl" || ext == ".obj" || ext == ".ply" || ext == ".vtp";
}

void write_surface(const std::string& path, const RefinedSurface& surface,
                   const std::vector<std::string>& attribute_names, const std::string& generator) {
    const std::string ext = detail::lowercase_extension(path);
    if (!is_surface_format(path))
        throw SettingError(printable(path) + ": a surface is written as " + surface_formats() + ", not '" +
                           printable(ext) + "'");
    if (ext == ".stl" && surface.triangles.size() > 0xFFFFFFFFu)
        throw SettingError(printable(path) + ": " + std::to_string(surface.triangles.size()) +
                           " triangles, more than a binary STL file counts: write .ply or .vtp");
    AtomicOutputFile out(path);
    auto values = std::make_unique<ValueWriter>(out);
    if (ext == ".stl")
        write_stl(*values, surface);
    else if (ext == ".obj")
        write_obj(out, surface, generator);
    else if (ext == ".ply")
        write_ply(*values, surface, attribute_names, generator);
    else
        write_vtp(*values, surface, attribute_names);
    values->flush();
    out.commit();
}

SurfaceRefineResult refine_surface_job(const PreparedRefineJob& job, const SurfaceMesh& surface,
                                       const std::string& name) {
    const RefineJobOptions& o = job.options();
    const std::uint32_t attributes = job.header().attribute_count;
    if (const FieldCriterion* field = job.field_criterion())
        return refine_surface(surface, *field, o.limits, attributes, o.threads, name);
    return refine_surface(surface, *job.sphere_criterion(), o.limits, attributes, o.threads, name);
}

}  // namespace tetstream
