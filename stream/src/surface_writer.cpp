// tetstream — the surface writer (surface_writer.h): spools, then one of
// four formats assembled from them.
#include "tetstream/stream/surface_writer.h"

#include <cctype>
#include <cinttypes>
#include <cstdio>
#include <cstring>

#include "file_extension.h"
#include "little_endian.h"
#include "spool.h"
#include "tetstream/core/error.h"
#include "tetstream/core/printable.h"
#include "tetstream/stream/atomic_file.h"
#include "xml_text.h"

namespace tetstream {
namespace {

/// An STL facet record: normal, three corners (float), attribute count.
constexpr std::size_t kStlFacetBytes = 50;

/// An attribute's name in a PLY header, which a space would end: letters,
/// digits, '_' and '.', others as '_'.
std::string ply_name(const std::string& name, std::uint32_t a) {
    if (name.empty()) return "attribute" + std::to_string(a);
    std::string out = name;
    for (char& c : out)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '.') c = '_';
    return out;
}

std::string vtk_name(const std::string& name, std::uint32_t a) {
    return name.empty() ? "attribute" + std::to_string(a) : detail::xml_attribute(name);
}

/// Values gathered into 1 MiB writes: a call to the file a value costs
/// more than the value.
class ValueWriter {
public:
    explicit ValueWriter(AtomicOutputFile& out) : out_(out), buffer_(new unsigned char[kBytes]) {}
    template <class T>
    void operator()(T v) {
        if (used_ + sizeof(T) > kBytes) flush();
        detail::put(buffer_.get() + used_, v);
        used_ += sizeof(T);
    }
    void bytes(const void* data, std::size_t n) {
        flush();
        out_.write(data, n);
    }
    void text(const std::string& s) { bytes(s.data(), s.size()); }
    /// Call before the file is committed.
    void flush() {
        out_.write(buffer_.get(), used_);
        used_ = 0;
    }

private:
    static constexpr std::size_t kBytes = std::size_t(1) << 20;
    AtomicOutputFile& out_;
    std::unique_ptr<unsigned char[]> buffer_;
    std::size_t used_ = 0;
};

}  // namespace

struct SurfaceWriter::Spools {
    Spools(const std::string& directory, const std::string& output, bool stl)
        : points(directory, output + " (points spool)"), triangles(directory, output + " (triangles spool)") {
        if (stl) facets = std::make_unique<detail::Spool>(directory, output + " (facets spool)");
    }
    detail::Spool points, triangles;
    std::unique_ptr<detail::Spool> facets;
    std::vector<unsigned char> facet_buffer;
};

const char* surface_formats() {
    return ".stl, .obj, .ply or .vtp";
}

bool is_surface_format(const std::string& path) {
    const std::string ext = detail::lowercase_extension(path);
    return ext == ".stl" || ext == ".obj" || ext == ".ply" || ext == ".vtp";
}

SurfaceWriter::SurfaceWriter(std::string path, std::vector<std::string> attribute_names, std::string generator)
    : path_(std::move(path)),
      extension_(detail::lowercase_extension(path_)),
      generator_(std::move(generator)),
      attribute_names_(std::move(attribute_names)) {
    if (!is_surface_format(path_))
        throw SettingError(printable(path_) + ": a surface is written as " + surface_formats() + ", not '" +
                           printable(extension_) + "'");
    if (attribute_names_.size() > std::size_t(kMaxVertexAttributes))
        throw SettingError(printable(path_) + ": more than " + std::to_string(kMaxVertexAttributes) + " attributes");
    spools_ = std::make_unique<Spools>(directory_of(path_), printable(path_), extension_ == ".stl");
}

SurfaceWriter::~SurfaceWriter() = default;

void SurfaceWriter::add_points(const SurfacePoint* points, std::size_t n) {
    if (extension_ == ".ply" && points_ + n > 0xFFFFFFFFu)
        throw SettingError(printable(path_) +
                           ": more than 2^32 - 1 points, past a .ply file's 32-bit numbers: "
                           "write .vtp");
    spools_->points.write(points, n * sizeof(SurfacePoint));
    points_ += n;
}

void SurfaceWriter::add_triangles(const SurfaceTriangle* triangles, const std::array<Vec3, 3>* corners, std::size_t n) {
    for (std::size_t t = 0; t < n; ++t)
        for (const std::uint64_t v : triangles[t])
            if (v >= points_)
                throw Error(printable(path_) + ": triangle " + std::to_string(triangles_ + t) + " names point " +
                            std::to_string(v) + " of " + std::to_string(points_));
    if (extension_ == ".stl" && triangles_ + n > 0xFFFFFFFFu)
        throw SettingError(printable(path_) +
                           ": more than 2^32 - 1 triangles, more than a binary STL file counts: "
                           "write .ply or .vtp");
    spools_->triangles.write(triangles, n * sizeof(SurfaceTriangle));
    triangles_ += n;
    if (!spools_->facets) return;
    std::vector<unsigned char>& buf = spools_->facet_buffer;
    buf.resize(n * kStlFacetBytes);
    for (std::size_t t = 0; t < n; ++t) {
        const std::array<Vec3, 3>& c = corners[t];
        Vec3 normal = cross(sub(c[1], c[0]), sub(c[2], c[0]));
        const double length = norm(normal);
        for (double& x : normal)
            x = length > 0 ? x / length : 0.0;
        unsigned char* p = buf.data() + t * kStlFacetBytes;
        for (const Vec3* v : {static_cast<const Vec3*>(&normal), &c[0], &c[1], &c[2]})
            for (int k = 0; k < 3; ++k, p += 4)
                detail::put(p, static_cast<float>((*v)[k]));
        detail::put(p, std::uint16_t(0));
    }
    spools_->facets->write(buf.data(), buf.size());
}

namespace {

void write_stl(ValueWriter& out, detail::Spool& facets, std::uint64_t triangles) {
    char header[80] = {};
    std::snprintf(header, sizeof header, "tetstream, %" PRIu64 " triangles", triangles);
    out.bytes(header, sizeof header);
    out(static_cast<std::uint32_t>(triangles));
    out.flush();
    facets.copy_to([&](const void* data, std::size_t n) { out.bytes(data, n); });
}

void write_obj(AtomicOutputFile& out, detail::Spool& points, detail::Spool& triangles, const std::string& generator,
               std::uint64_t point_count, std::uint64_t triangle_count) {
    std::FILE* f = out.stream();
    std::fprintf(f, "# %s\n# %" PRIu64 " points, %" PRIu64 " triangles\n", printable(generator).c_str(), point_count,
                 triangle_count);
    points.for_each_block<SurfacePoint>([&](const SurfacePoint* p, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i)
            std::fprintf(f, "v %.17g %.17g %.17g\n", p[i].position[0], p[i].position[1], p[i].position[2]);
    });
    triangles.for_each_block<SurfaceTriangle>([&](const SurfaceTriangle* t, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i)
            std::fprintf(f, "f %" PRIu64 " %" PRIu64 " %" PRIu64 "\n", t[i][0] + 1, t[i][1] + 1, t[i][2] + 1);
    });
}

void write_ply(ValueWriter& out, detail::Spool& points, detail::Spool& triangles, const std::vector<std::string>& names,
               const std::string& generator, std::uint64_t point_count, std::uint64_t triangle_count) {
    const auto attributes = static_cast<std::uint32_t>(names.size());
    std::string header = "ply\nformat binary_little_endian 1.0\ncomment " + printable(generator) + "\nelement vertex ";
    header += std::to_string(point_count);
    header += "\nproperty double x\nproperty double y\nproperty double z\nproperty uint level\n";
    for (std::uint32_t a = 0; a < attributes; ++a)
        header += "property double " + ply_name(names[a], a) + "\n";
    header += "element face " + std::to_string(triangle_count);
    header += "\nproperty list uchar uint vertex_indices\nend_header\n";
    out.text(header);
    points.for_each_block<SurfacePoint>([&](const SurfacePoint* p, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i) {
            for (const double x : p[i].position)
                out(x);
            out(p[i].level);
            for (std::uint32_t a = 0; a < attributes; ++a)
                out(p[i].attributes[a]);
        }
    });
    triangles.for_each_block<SurfaceTriangle>([&](const SurfaceTriangle* t, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i) {
            out(std::uint8_t(3));
            for (const std::uint64_t v : t[i])
                out(static_cast<std::uint32_t>(v));
        }
    });
}

/// VTK XML PolyData, one piece, every array raw in the appended block
/// (UInt64 sizes): the levels, the attributes, the points, the triangles'
/// connectivity and offsets. Each point array is one pass over the spool.
void write_vtp(ValueWriter& out, detail::Spool& points, detail::Spool& triangles, const std::vector<std::string>& names,
               std::uint64_t np, std::uint64_t nt) {
    const auto attributes = static_cast<std::uint32_t>(names.size());
    std::uint64_t offset = 0;
    std::string xml =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
        "header_type=\"UInt64\">\n<PolyData>\n<Piece NumberOfPoints=\"";
    xml += std::to_string(np) + "\" NumberOfPolys=\"" + std::to_string(nt) + "\">\n";
    const auto array = [&](const std::string& type, const std::string& name, int components, std::uint64_t bytes) {
        xml += "<DataArray type=\"" + type + "\" Name=\"" + name + "\" NumberOfComponents=\"" +
               std::to_string(components) + "\" format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
        offset += 8 + bytes;
    };
    xml += "<PointData>\n";
    array("UInt32", "level", 1, 4 * np);
    for (std::uint32_t a = 0; a < attributes; ++a)
        array("Float64", vtk_name(names[a], a), 1, 8 * np);
    xml += "</PointData>\n<Points>\n";
    array("Float64", "Points", 3, 24 * np);
    xml += "</Points>\n<Polys>\n";
    array("Int64", "connectivity", 1, 24 * nt);
    array("Int64", "offsets", 1, 8 * nt);
    xml += "</Polys>\n</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
    out.text(xml);
    const auto each_point = [&](auto&& put) {
        points.for_each_block<SurfacePoint>([&](const SurfacePoint* p, std::size_t n) {
            for (std::size_t i = 0; i < n; ++i)
                put(p[i]);
        });
    };
    out(4 * np);
    each_point([&](const SurfacePoint& p) { out(p.level); });
    for (std::uint32_t a = 0; a < attributes; ++a) {
        out(8 * np);
        each_point([&](const SurfacePoint& p) { out(p.attributes[a]); });
    }
    out(24 * np);
    each_point([&](const SurfacePoint& p) {
        for (const double x : p.position)
            out(x);
    });
    out(24 * nt);
    triangles.for_each_block<SurfaceTriangle>([&](const SurfaceTriangle* t, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i)
            for (const std::uint64_t v : t[i])
                out(static_cast<std::int64_t>(v));
    });
    out(8 * nt);
    for (std::uint64_t t = 1; t <= nt; ++t)
        out(static_cast<std::int64_t>(3 * t));
    out.text("\n</AppendedData>\n</VTKFile>\n");
}

}  // namespace

void SurfaceWriter::finish() {
    AtomicOutputFile out(path_);
    auto values = std::make_unique<ValueWriter>(out);
    Spools& s = *spools_;
    if (extension_ == ".stl")
        write_stl(*values, *s.facets, triangles_);
    else if (extension_ == ".obj")
        write_obj(out, s.points, s.triangles, generator_, points_, triangles_);
    else if (extension_ == ".ply")
        write_ply(*values, s.points, s.triangles, attribute_names_, generator_, points_, triangles_);
    else
        write_vtp(*values, s.points, s.triangles, attribute_names_, points_, triangles_);
    values->flush();
    out.commit();
    spools_.reset();
}

}  // namespace tetstream
