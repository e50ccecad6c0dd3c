// Fuzz target: the mesh importers (stream/src/import_mesh.cpp). The first
// byte picks the format (Gmsh .msh, MEDIT .mesh, VTK .vtu, legacy VTK .vtk,
// TetGen, and .msh and .vtu again through the bounded-memory import, in
// 1 MiB: import_bounded.cpp); the rest is the file, imported to a .tets file as `tetstream
// import` does. TetGen's mesh is two or three files: the rest is cut at its
// first two zero bytes into .node, .ele and (where there is a third part)
// .face.
#include "fuzz_target.h"
#include "tetstream/stream/mesh_jobs.h"

#include <cstring>
#include <memory>
#include <stdexcept>
#include <vector>

namespace {

/// The TetGen files of `data`: up to its first zero byte the .node, then up
/// to the next the .ele, the rest the .face (no zero byte: a .node alone;
/// one: no .face). Returns the .node's path.
std::string tetgen_files(const std::uint8_t* data, std::size_t size,
                         std::vector<std::unique_ptr<tetstream::fuzz::BytesFile>>& files) {
    static const char* const kParts[] = {".node", ".ele", ".face"};
    std::size_t start = 0;
    for (int part = 0; part < 2; ++part) {
        const void* zero = start < size ? std::memchr(data + start, 0, size - start) : nullptr;
        if (!zero) break;
        const std::size_t end = std::size_t(static_cast<const std::uint8_t*>(zero) - data);
        files.push_back(std::make_unique<tetstream::fuzz::BytesFile>(data + start, end - start, kParts[part]));
        start = end + 1;
    }
    start = std::min(start, size);
    files.push_back(std::make_unique<tetstream::fuzz::BytesFile>(data + start, size - start, kParts[files.size()]));
    return files.front()->path();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    static const char* const kExtensions[] = {".msh", ".mesh", ".vtu", ".vtk", "", ".msh", ".vtu"};
    std::vector<std::unique_ptr<tetstream::fuzz::BytesFile>> files;
    tetstream::ImportOptions o;
    const int format = data[0] % 7;
    if (format == 4) {
        o.input = tetgen_files(data + 1, size - 1, files);
    } else {
        files.push_back(std::make_unique<tetstream::fuzz::BytesFile>(data + 1, size - 1, kExtensions[format]));
        o.input = files.front()->path();
    }
    if (format >= 5) o.memory_bytes = 1 << 20;
    o.output = files.front()->sibling("imported.tets");
    o.chunk_tets = 64;
    try {
        tetstream::import_mesh(o);
    } catch (const tetstream::FormatError&) {
    } catch (const tetstream::IoError&) {
    } catch (const tetstream::SettingError&) {
    }
    return 0;
}
