// tetstream grid: make level sets with OpenVDB's own tools, and describe
// .vdb files, so a new user can start without a grid of their own.
#include "grid_commands.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Count.h>
#include <openvdb/tools/LevelSetPlatonic.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/MeshToVolume.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "physical_memory.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream::cli {
namespace {

namespace fs = std::filesystem;

void write_grid(openvdb::FloatGrid::Ptr grid, const GridMakeOptions& o) {
    if (grid->activeVoxelCount() == 0)
        throw std::invalid_argument(o.output + ": the level set has no active voxel (is the shape finite and larger "
                                               "than a voxel?): not written");
    grid->setName(o.name);
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    // OpenVDB writes by path and does not report a short write (a full
    // disk leaves a truncated file it calls written): write the temporary,
    // read every grid back in full, and only then give it its name.
    AtomicOutputFile out(o.output);
    out.close_for_path_writer();
    try {
        openvdb::io::File file(out.temporary());
        openvdb::GridPtrVec grids{grid};
        file.write(grids);
        file.close();
        openvdb::io::File check(out.temporary());
        check.open(false);
        const openvdb::GridBase::Ptr back = check.readGrid(o.name);
        if (!back || back->activeVoxelCount() != grid->activeVoxelCount())
            throw IoError(o.output + ": the written grid does not read back whole (disk full?)");
        check.close();
    } catch (const openvdb::Exception& e) {
        throw IoError(o.output + ": writing the grid failed (disk full?): " + e.what());
    }
    out.commit();
    std::printf("%s: level set '%s', voxel %g, half-width %g voxels, %llu active voxels\n", o.output.c_str(),
                o.name.c_str(), o.voxel, o.half_width, static_cast<unsigned long long>(grid->activeVoxelCount()));
}

/// Refuses a level set whose narrow band would not fit in memory, or that
/// would hold no surface, before OpenVDB allocates it. The band is the
/// shape's surface thickened by w = half_width voxels on both sides; its
/// volume is at most area * 2w + 4 pi size w^2 + 4/3 pi w^3 (Steiner's formula
/// for a convex shape of diameter `size`; for a sphere it is the exact
/// shell), about 8 bytes a voxel in a float tree's leaves and masks.
void check_band(const GridMakeOptions& o, double area, double size, double band_volume, const std::string& what) {
    char text[400];
    if (!std::isfinite(area) || !std::isfinite(size) || !(size > 0.0))
        throw std::invalid_argument(what + ": the shape's size must be a positive finite number");
    if (!(o.voxel > 0.0) || !std::isfinite(o.voxel)) throw std::invalid_argument(what + ": --voxel must be positive");
    if (size < 2.0 * o.voxel) {
        std::snprintf(text, sizeof text,
                      "%s: the shape (size %g) is smaller than two voxels (--voxel %g): the grid would hold no "
                      "surface",
                      what.c_str(), size, o.voxel);
        throw std::invalid_argument(text);
    }
    const double voxels = band_volume / (o.voxel * o.voxel * o.voxel);
    const double bytes = 8.0 * voxels, limit = 0.5 * physical_memory_bytes();
    if (!(voxels < 4e9) || bytes > limit) {
        std::snprintf(text, sizeof text,
                      "%s: about %.3g voxels (%.3g GB) at --voxel %g and --half-width %g, more than half this "
                      "machine's %.3g GB of memory: use a larger voxel or a narrower band",
                      what.c_str(), voxels, bytes * 1e-9, o.voxel, o.half_width, physical_memory_bytes() * 1e-9);
        throw std::invalid_argument(text);
    }
}

double convex_band_volume(double area, double size, double w) {
    return area * 2.0 * w + 4.0 * M_PI * size * w * w + 4.0 / 3.0 * M_PI * w * w * w;
}

struct Surface {
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
};

[[noreturn]] void bad(const std::string& path, const std::string& where, const std::string& what) {
    throw FormatError(path + ": " + where + ": " + what);
}

void check_point(const std::string& path, const openvdb::Vec3s& p, std::size_t n) {
    for (int a = 0; a < 3; ++a)
        if (!std::isfinite(p[a])) bad(path, "vertex " + std::to_string(n), "non-finite coordinate");
}

/// STL stores each triangle with its own three corners: weld equal
/// positions so the surface is one connected, closed mesh.
Surface weld(Surface soup) {
    struct Hash {
        std::size_t operator()(const openvdb::Vec3s& p) const {
            std::uint32_t b[3];
            std::memcpy(b, p.asPointer(), 12);
            return (std::size_t(b[0]) * 0x9e3779b1u) ^ (std::size_t(b[1]) * 0x85ebca6bu) ^ b[2];
        }
    };
    std::unordered_map<openvdb::Vec3s, openvdb::Index32, Hash> index;
    Surface out;
    std::vector<openvdb::Index32> remap(soup.points.size());
    for (std::size_t i = 0; i < soup.points.size(); ++i) {
        auto [it, fresh] = index.try_emplace(soup.points[i], static_cast<openvdb::Index32>(out.points.size()));
        if (fresh) out.points.push_back(soup.points[i]);
        remap[i] = it->second;
    }
    for (const auto& t : soup.triangles)
        out.triangles.emplace_back(remap[t[0]], remap[t[1]], remap[t[2]]);
    return out;
}

Surface read_stl(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open");
    const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    Surface s;
    // Binary STL: 80-byte header, u32 count, 50 bytes a triangle. ASCII
    // files start with "solid" but so do some binary ones: trust the size.
    if (data.size() >= 84) {
        std::uint32_t n;
        std::memcpy(&n, data.data() + 80, 4);
        if (84 + 50 * std::uint64_t(n) == data.size()) {
            for (std::uint32_t t = 0; t < n; ++t) {
                const char* p = data.data() + 84 + 50 * std::size_t(t) + 12;
                for (int k = 0; k < 3; ++k) {
                    float xyz[3];
                    std::memcpy(xyz, p + 12 * k, 12);
                    s.points.emplace_back(xyz[0], xyz[1], xyz[2]);
                    check_point(path, s.points.back(), s.points.size());
                }
                s.triangles.emplace_back(3 * t, 3 * t + 1, 3 * t + 2);
            }
            return weld(std::move(s));
        }
    }
    std::istringstream text(data);
    std::string word;
    std::size_t line_vertices = 0;
    while (text >> word) {
        if (word == "vertex") {
            openvdb::Vec3s p;
            if (!(text >> p[0] >> p[1] >> p[2]))
                bad(path, "vertex " + std::to_string(s.points.size() + 1), "expected x y z");
            check_point(path, p, s.points.size() + 1);
            s.points.push_back(p);
            if (++line_vertices % 3 == 0) {
                const auto b = static_cast<openvdb::Index32>(s.points.size() - 3);
                s.triangles.emplace_back(b, b + 1, b + 2);
            }
        }
    }
    if (s.triangles.empty()) bad(path, "file", "no triangles (not an STL file?)");
    return weld(std::move(s));
}

Surface read_obj(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw IoError(path + ": cannot open");
    Surface s;
    std::string line;
    std::size_t number = 0;
    while (std::getline(in, line)) {
        ++number;
        std::istringstream l(line);
        std::string tag;
        l >> tag;
        if (tag == "v") {
            openvdb::Vec3s p;
            if (!(l >> p[0] >> p[1] >> p[2])) bad(path, "line " + std::to_string(number), "expected v x y z");
            check_point(path, p, s.points.size() + 1);
            s.points.push_back(p);
        } else if (tag == "f") {
            std::vector<long> idx;
            std::string v;
            while (l >> v) {
                const long i = std::stol(v.substr(0, v.find('/')));
                const long j = i < 0 ? static_cast<long>(s.points.size()) + i : i - 1;
                if (j < 0 || j >= static_cast<long>(s.points.size()))
                    bad(path, "line " + std::to_string(number),
                        "face refers to vertex " + v + " of " + std::to_string(s.points.size()));
                idx.push_back(j);
            }
            if (idx.size() < 3) bad(path, "line " + std::to_string(number), "a face needs three vertices");
            for (std::size_t k = 1; k + 1 < idx.size(); ++k)  // fan
                s.triangles.emplace_back(idx[0], idx[k], idx[k + 1]);
        }
    }
    if (s.triangles.empty()) bad(path, "file", "no faces");
    return s;
}

Surface read_ply(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open");
    std::string line, format;
    std::size_t vertices = 0, faces = 0, line_no = 0;
    std::vector<std::string> vertex_props;
    std::string current;
    std::string face_count_type, face_index_type;
    while (std::getline(in, line)) {
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::istringstream l(line);
        std::string w;
        l >> w;
        if (line_no == 1 && w != "ply") bad(path, "line 1", "not a PLY file");
        if (w == "format") l >> format;
        if (w == "element") {
            l >> current;
            if (current == "vertex") l >> vertices;
            if (current == "face") l >> faces;
        }
        if (w == "property" && current == "vertex") {
            std::string type, name;
            l >> type >> name;
            vertex_props.push_back(type + " " + name);
        }
        if (w == "property" && current == "face") {
            std::string list, name;
            l >> list >> face_count_type >> face_index_type >> name;
        }
        if (w == "end_header") break;
    }
    if (format != "ascii" && format != "binary_little_endian")
        bad(path, "header", "format '" + format + "' is not supported (ascii, binary_little_endian)");
    auto size_of = [&](const std::string& t) -> int {
        if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
        if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
        if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
        if (t == "double" || t == "float64") return 8;
        bad(path, "header", "unknown property type " + t);
    };
    auto read_value = [&](const std::string& t) -> double {
        if (format == "ascii") {
            double v;
            if (!(in >> v)) bad(path, "body", "truncated");
            return v;
        }
        unsigned char b[8];
        const int n = size_of(t);
        if (!in.read(reinterpret_cast<char*>(b), n)) bad(path, "body", "truncated");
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
        if (n == 1) return t[0] == 'u' ? double(b[0]) : double(static_cast<signed char>(b[0]));
        if (n == 2) {
            std::uint16_t u;
            std::memcpy(&u, b, 2);
            return t[0] == 'u' ? double(u) : double(static_cast<std::int16_t>(u));
        }
        std::uint32_t u;
        std::memcpy(&u, b, 4);
        return t[0] == 'u' ? double(u) : double(static_cast<std::int32_t>(u));
    };
    Surface s;
    for (std::size_t i = 0; i < vertices; ++i) {
        openvdb::Vec3s p(0.f);
        for (const std::string& prop : vertex_props) {
            const std::string type = prop.substr(0, prop.find(' ')), name = prop.substr(prop.find(' ') + 1);
            const double v = read_value(type);
            if (name == "x") p[0] = static_cast<float>(v);
            if (name == "y") p[1] = static_cast<float>(v);
            if (name == "z") p[2] = static_cast<float>(v);
        }
        check_point(path, p, i + 1);
        s.points.push_back(p);
    }
    for (std::size_t f = 0; f < faces; ++f) {
        const auto n = static_cast<std::size_t>(read_value(face_count_type));
        std::vector<openvdb::Index32> idx;
        for (std::size_t k = 0; k < n; ++k) {
            const double v = read_value(face_index_type);
            if (!(v >= 0 && v < double(vertices))) bad(path, "face " + std::to_string(f), "vertex index out of range");
            idx.push_back(static_cast<openvdb::Index32>(v));
        }
        for (std::size_t k = 1; k + 1 < idx.size(); ++k)
            s.triangles.emplace_back(idx[0], idx[k], idx[k + 1]);
    }
    if (s.triangles.empty()) bad(path, "file", "no faces");
    return s;
}

}  // namespace

int run_grid_sphere(const GridMakeOptions& o, const std::array<double, 3>& center, double radius) {
    for (double c : center)
        if (!std::isfinite(c)) throw std::invalid_argument("grid sphere: --center must be finite");
    // The shell between radius - w and radius + w, expanded (no cancellation).
    const double w = o.half_width * o.voxel;
    const double shell = radius > w ? 4.0 / 3.0 * M_PI * (6.0 * radius * radius * w + 2.0 * w * w * w)
                                    : 4.0 / 3.0 * M_PI * std::pow(radius + w, 3);
    check_band(o, 4.0 * M_PI * radius * radius, 2.0 * radius, shell, "grid sphere");
    openvdb::initialize();
    write_grid(openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
                   static_cast<float>(radius), openvdb::Vec3f(float(center[0]), float(center[1]), float(center[2])),
                   static_cast<float>(o.voxel), static_cast<float>(o.half_width)),
               o);
    return 0;
}

int run_grid_box(const GridMakeOptions& o, const std::array<double, 3>& lo, const std::array<double, 3>& hi) {
    for (int a = 0; a < 3; ++a)
        if (!(hi[a] > lo[a]) || !std::isfinite(lo[a]) || !std::isfinite(hi[a]))
            throw std::invalid_argument("grid box: --max must exceed --min on every axis, both finite");
    const double dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    const double area = 2.0 * (dx * dy + dy * dz + dz * dx), diameter = std::sqrt(dx * dx + dy * dy + dz * dz);
    check_band(o, area, std::min({dx, dy, dz}), convex_band_volume(area, diameter, o.half_width * o.voxel),
               "grid box");
    openvdb::initialize();
    const auto transform = openvdb::math::Transform::createLinearTransform(o.voxel);
    write_grid(openvdb::tools::createLevelSetBox<openvdb::FloatGrid>(
                   openvdb::math::BBox<openvdb::Vec3s>(openvdb::Vec3s(float(lo[0]), float(lo[1]), float(lo[2])),
                                                       openvdb::Vec3s(float(hi[0]), float(hi[1]), float(hi[2]))),
                   *transform, static_cast<float>(o.half_width)),
               o);
    return 0;
}

int run_grid_platonic(const GridMakeOptions& o, int faces, double scale, const std::array<double, 3>& center) {
    if (faces != 4 && faces != 6 && faces != 8 && faces != 12 && faces != 20)
        throw std::invalid_argument("grid platonic: --faces must be 4, 6, 8, 12 or 20");
    for (double c : center)
        if (!std::isfinite(c)) throw std::invalid_argument("grid platonic: --center must be finite");
    // Within the sphere of radius `scale` about the centre: its area bounds the solid's.
    check_band(o, 4.0 * M_PI * scale * scale, scale,
               convex_band_volume(4.0 * M_PI * scale * scale, 2.0 * scale, o.half_width * o.voxel), "grid platonic");
    openvdb::initialize();
    write_grid(
        openvdb::tools::createLevelSetPlatonic<openvdb::FloatGrid>(
            faces, static_cast<float>(scale), openvdb::Vec3f(float(center[0]), float(center[1]), float(center[2])),
            static_cast<float>(o.voxel), static_cast<float>(o.half_width)),
        o);
    return 0;
}

int run_grid_from_mesh(const GridMakeOptions& o, const std::string& surface) {
    openvdb::initialize();
    std::string ext = fs::path(surface).extension().string();
    for (char& c : ext)
        c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    Surface s;
    if (ext == ".stl")
        s = read_stl(surface);
    else if (ext == ".obj")
        s = read_obj(surface);
    else if (ext == ".ply")
        s = read_ply(surface);
    else
        throw std::invalid_argument(surface + ": unknown surface format '" + ext + "' (.stl, .obj, .ply)");
    const auto transform = openvdb::math::Transform::createLinearTransform(o.voxel);
    std::vector<openvdb::Vec4I> quads;
    auto grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*transform, s.points, s.triangles, quads,
                                                                   static_cast<float>(o.half_width));
    std::printf("%s: %zu vertices, %zu triangles\n", surface.c_str(), s.points.size(), s.triangles.size());
    write_grid(grid, o);
    return 0;
}

int run_grid_info(const std::string& path) {
    openvdb::initialize();
    openvdb::io::File file(path);
    try {
        file.open();
    } catch (const std::exception& e) {
        throw GridError(path + ": cannot read as an OpenVDB file: " + e.what());
    }
    std::printf("%s:\n", path.c_str());
    for (auto it = file.beginName(); it != file.endName(); ++it) {
        openvdb::GridBase::Ptr g = file.readGrid(it.gridName());
        const openvdb::CoordBBox box = g->evalActiveVoxelBoundingBox();
        const openvdb::Vec3d lo = g->indexToWorld(box.min().asVec3d()), hi = g->indexToWorld(box.max().asVec3d());
        std::printf("  %-16s %-8s %-12s voxel %g, %llu active voxels, active box [%g %g %g] .. [%g %g %g]",
                    g->getName().c_str(), g->valueType().c_str(),
                    openvdb::GridBase::gridClassToString(g->getGridClass()).c_str(), g->voxelSize()[0],
                    static_cast<unsigned long long>(g->activeVoxelCount()), lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
        if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) {
            const auto range = openvdb::tools::minMax(f->tree());
            std::printf(", values %g .. %g, background %g", range.min(), range.max(), f->background());
        }
        std::printf("\n");
    }
    file.close();
    return 0;
}

}  // namespace tetstream::cli
