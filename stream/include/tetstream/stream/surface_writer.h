// tetstream — writing a triangle surface as .stl, .obj, .ply or .vtp, out
// of core.
//
// The writer takes points and triangles as they come, in any number of
// calls, and spools them to scratch files beside the output (spool.h):
// every format wants its counts before its data, and .vtp each array
// contiguous, so nothing can be written until the last triangle is known.
// finish() assembles the output from the spools into an AtomicOutputFile
// (atomic_file.h): it appears under its name only when complete. Memory: a
// few buffers of 1 MiB, whatever the size of the surface; disk: about 64
// bytes a point and 24 a triangle beside the output (and 50 a triangle for
// .stl), given back at the end.
//
// Formats, by the extension of the path, case-insensitive: .stl (binary,
// float, at most 2^32 - 1 triangles), .obj (text, 17 digits), .ply (binary
// little-endian: double coordinates, the level and the attributes as vertex
// properties, 32-bit indices), .vtp (VTK XML PolyData, raw appended, UInt64
// headers, Int64 connectivity: the level and the attributes as point data).
//
// Thread safety: one writer per output, used by one thread at a time.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tetstream/core/geometry.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

/// A point as the writer takes it: its position, its level (the refinement
/// level it was made at) and up to kMaxVertexAttributes sampled values.
struct SurfacePoint {
    Vec3 position{};
    std::uint32_t level = 0;
    std::array<double, kMaxVertexAttributes> attributes{};
};

/// Three point numbers, counter-clockwise seen from the side the normal
/// points to.
using SurfaceTriangle = std::array<std::uint64_t, 3>;

/// The surface formats SurfaceWriter takes, for messages: ".stl, .obj, .ply or .vtp".
const char* surface_formats();
/// Whether SurfaceWriter takes `path`'s extension.
bool is_surface_format(const std::string& path);

class SurfaceWriter {
public:
    /// `attribute_names`: one for each attribute a point carries (at most
    /// kMaxVertexAttributes; an empty name is written "attributeN").
    /// Throws SettingError for an extension it does not write, IoError when
    /// the output's directory is not writable.
    SurfaceWriter(std::string path, std::vector<std::string> attribute_names, std::string generator);
    ~SurfaceWriter();
    SurfaceWriter(const SurfaceWriter&) = delete;
    SurfaceWriter& operator=(const SurfaceWriter&) = delete;

    /// Appends points; the first gets number 0, the next the next number.
    /// Throws SettingError past what the format can number (.ply: 2^32).
    void add_points(const SurfacePoint* points, std::size_t n);
    /// Appends triangles over points already added, with their corners'
    /// positions (STL stores positions, not numbers). Throws Error for a
    /// number not yet given to a point, SettingError past what the format
    /// can count (.stl: 2^32 - 1 triangles).
    void add_triangles(const SurfaceTriangle* triangles, const std::array<Vec3, 3>* corners, std::size_t n);
    /// Writes the output and renames it to its path. Throws IoError.
    void finish();

    const std::string& path() const { return path_; }
    std::uint64_t point_count() const { return points_; }
    std::uint64_t triangle_count() const { return triangles_; }

private:
    struct Spools;
    std::string path_, extension_, generator_;
    std::vector<std::string> attribute_names_;
    std::unique_ptr<Spools> spools_;
    std::uint64_t points_ = 0, triangles_ = 0;
};

}  // namespace tetstream
