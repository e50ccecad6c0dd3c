// Fuzz target: the mesh importers (stream/src/import_mesh.cpp). The first
// byte picks the format (Gmsh .msh, MEDIT .mesh, VTK .vtu, legacy VTK .vtk);
// the rest is the
// file, imported to a .tets file as `tetstream import` does.
#include "fuzz_target.h"
#include "tetstream/stream/mesh_jobs.h"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    static const char* const kExtensions[] = {".msh", ".mesh", ".vtu", ".vtk"};
    tetstream::fuzz::BytesFile file(data + 1, size - 1, kExtensions[data[0] % 4]);
    tetstream::ImportOptions o;
    o.input = file.path();
    o.output = file.sibling("imported.tets");
    o.chunk_tets = 64;
    try {
        tetstream::import_mesh(o);
    } catch (const tetstream::FormatError&) {
    } catch (const tetstream::IoError&) {
    } catch (const tetstream::SettingError&) {
    }
    return 0;
}
