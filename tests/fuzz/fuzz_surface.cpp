// Fuzz target: the surface readers of `grid from-mesh`
// (stream/surface_mesh.h). The first byte picks the format (.stl, .obj,
// .ply); the rest is the file, read and checked for closure.
#include "fuzz_target.h"
#include "tetstream/stream/surface_mesh.h"
#include "tetstream/stream/tets_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    static const char* const kExtensions[] = {".stl", ".obj", ".ply"};
    tetstream::fuzz::BytesFile file(data + 1, size - 1, kExtensions[data[0] % 3]);
    try {
        const tetstream::SurfaceMesh s = tetstream::read_surface(file.path());
        for (const auto& t : s.triangles)
            for (std::uint32_t i : t)
                if (i >= s.points.size()) __builtin_trap();  // the contract: every corner a point
        tetstream::count_unpaired_edges(s);
    } catch (const tetstream::FormatError&) {
    } catch (const tetstream::IoError&) {
    }
    return 0;
}
