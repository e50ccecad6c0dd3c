// tetstream — an input mesh written to a .tets file chunk by chunk.
//
// The one chunker of `gen box` (cubic bricks of cells) and `import` (runs of
// a Hilbert order of the centroids), and of any producer of input meshes:
// the caller decides which tetrahedra make a chunk and in what order, this
// numbers the chunk's vertices locally, records each tetrahedron with its
// own faces and its index as origin, writes the chunk and reports progress.
// A chunk's vertices are unique within it (the format's rule, checked by
// TetsWriter): add_vertex is for a caller that numbers them itself (a brick
// of a box, vertex by vertex), intern for one that names them by a global
// number (a mesh file's nodes), first use adding the vertex.
//
// Contract: begin_chunk, then vertices and tetrahedra (each corner a local
// number already given in this chunk), then end_chunk; chunks are numbered
// 0, 1, ... in the order written; finish() after the last. The output
// appears under its name only then (TetsWriter, atomic_file.h). Thread
// safety: one object, one thread.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "tetstream/stream/progress.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {

/// Position along a 3-D Hilbert curve of a point with 21-bit coordinates
/// (Skilling, "Programming the Hilbert curve", 2004): chunks cut from runs
/// of this order are spatially coherent (import's order of centroids).
std::uint64_t hilbert_index(std::array<std::uint32_t, 3> x);

class MeshChunkWriter {
public:
    /// A mesh file at `output` written by `generator` (the header's), of
    /// `chunk_count` chunks (for progress), progress named `task`.
    MeshChunkWriter(const std::string& output, const std::string& generator, std::uint64_t chunk_count,
                    const ProgressCallback& progress, std::string task);
    /// A mesh of the header's attributes and tags (its kind is set to
    /// mesh): in a tagged one, every tetrahedron is added with its tags.
    MeshChunkWriter(const std::string& output, TetsHeader header, std::uint64_t chunk_count,
                    const ProgressCallback& progress, std::string task);

    void begin_chunk();
    /// The vertex's local number: the next one.
    std::uint32_t add_vertex(const Vertex& v) {
        chunk_.vertices.push_back(v);
        return static_cast<std::uint32_t>(chunk_.vertices.size() - 1);
    }
    /// The local number of input vertex `global`, adding vertex_of() the
    /// first time this chunk uses it.
    template <class VertexOf>
    std::uint32_t intern(std::uint64_t global, VertexOf&& vertex_of) {
        auto [it, inserted] = local_.try_emplace(global, static_cast<std::uint32_t>(chunk_.vertices.size()));
        if (inserted) chunk_.vertices.push_back(vertex_of());
        return it->second;
    }
    /// A positively oriented tetrahedron of local vertices, with its own faces.
    void add_tet(const std::array<std::uint32_t, 4>& local) {
        chunk_.tets.push_back({local, static_cast<std::uint32_t>(chunk_.tets.size()), kOwnFaces});
    }
    /// The same, in a tagged mesh: its region, element and face tags (face
    /// g opposite corner g of `local`); `tags.origin` is set here.
    void add_tet(const std::array<std::uint32_t, 4>& local, OriginTags tags) {
        tags.origin = static_cast<std::uint32_t>(chunk_.tets.size());
        chunk_.origins.push_back(tags);
        add_tet(local);
    }
    /// Writes the chunk (TetsWriter checks it).
    void end_chunk();
    TetsSummary finish();

private:
    TetsWriter writer_;
    ProgressCallback callback_;  ///< a copy: the throttle holds a reference
    ProgressThrottle progress_;
    ChunkData chunk_;
    std::unordered_map<std::uint64_t, std::uint32_t> local_;
    std::uint64_t next_chunk_ = 0;
};

}  // namespace tetstream
