// tetstream info: what a .tets file holds; see mesh_jobs.h.
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "tetstream/stream/mesh_jobs.h"

namespace tetstream {

std::string describe(const std::string& path, bool check_chunks) {
    TetsReader r(path);  // throws for an incomplete or damaged file
    const TetsHeader& h = r.header();
    const TetsSummary& s = r.summary();
    if (check_chunks) {
        ChunkData c;
        for (std::uint64_t k = 0; k < r.chunk_count(); ++k)
            r.read_chunk(k, c);  // checksums, indices, coordinates: throws FormatError naming the chunk
    }
    std::ostringstream out;
    out.precision(10);
    // The newest minor version this reader knows of the file's major one.
    const std::uint32_t known_minor = h.version_major == kTetsTaggedVersionMajor ? kTetsCellValuesVersionMinor
                                      : h.version_major >= kTetsVersionMajor     ? kTetsVersionMinor
                                                                                 : 0;
    out << path << ": tetstream chunked tetrahedra, format " << h.version_major << "." << h.version_minor
        << (h.version_minor > known_minor
                ? " (a newer minor version than this reader's " + std::to_string(h.version_major) + "." +
                      std::to_string(known_minor) + ": what it added is not read)"
                : std::string())
        << (check_chunks ? ", complete, every chunk read and its checksum valid\n"
                         : ", complete (header, index and trailer valid; the chunks were not read: a full check "
                           "reads them and their checksums)\n");
    out << "  kind           " << (h.kind == TetsKind::mesh ? "mesh (input)" : "leaves (refined)") << "\n";
    if (!h.generator.empty()) out << "  generator      " << h.generator << "\n";
    out << "  tetrahedra     " << s.tet_count << "\n";
    out << "  vertex records " << s.vertex_records << " (vertices shared between chunks counted per chunk)\n";
    out << "  chunks         " << s.chunk_count;
    if (s.source_chunk_count) out << " (from " << s.source_chunk_count << " input chunks)";
    out << "\n";
    out << "  bounding box   [" << s.bbox_min[0] << ", " << s.bbox_max[0] << "] x [" << s.bbox_min[1] << ", "
        << s.bbox_max[1] << "] x [" << s.bbox_min[2] << ", " << s.bbox_max[2] << "]\n";
    out << "  volume         " << s.volume << "\n";
    out << "  attributes     " << h.attribute_count;
    for (std::uint32_t a = 0; a < h.attribute_count; ++a)
        out << (a ? ", " : " (") << h.attribute_names[a] << (a + 1 == h.attribute_count ? ")" : "");
    out << " + level\n";
    if (h.tagged) {
        // Regions, then boundaries: "1 (fluid), 2" (names where the input gave them).
        for (const std::uint32_t dimension : {3u, 2u}) {
            out << (dimension == 3 ? "  regions        " : "  boundaries     ");
            bool any = false;
            for (const TagName& n : h.tag_names)
                if (n.dimension == dimension) {
                    out << (any ? ", " : "") << n.tag << (n.name.empty() ? "" : " (" + n.name + ")");
                    any = true;
                }
            out << (any ? "" : "none") << "\n";
        }
        out << "  cell values    ";
        if (h.cell_names.empty()) out << "none";
        for (std::size_t i = 0; i < h.cell_names.size(); ++i)
            out << (i ? ", " : std::to_string(h.cell_names.size()) + " (") << h.cell_names[i]
                << (i + 1 == h.cell_names.size() ? "), the input cell's, on every tetrahedron" : "");
        out << "\n";
        out << "  provenance     every tetrahedron names the input element it came from\n";
    }
    out << "  content digest " << hex_digest(s.digest) << "\n";
    if (s.chunk_count) {
        std::uint64_t lo = ~std::uint64_t(0), hi = 0, bytes = 0;
        for (const ChunkEntry& e : r.index()) {
            lo = std::min(lo, e.tet_count);
            hi = std::max(hi, e.tet_count);
            bytes += e.bytes;
        }
        out << "  chunk table    " << lo << " to " << hi << " tetrahedra a chunk, mean "
            << double(s.tet_count) / double(s.chunk_count) << "; " << double(bytes) / double(s.chunk_count) * 1e-6
            << " MB a chunk; " << double(bytes) / double(std::max<std::uint64_t>(1, s.tet_count))
            << " bytes a tetrahedron\n";
    }
    return out.str();
}

}  // namespace tetstream
