// tetstream — one global number for each distinct vertex of a sequence of
// chunks, out of core.
//
// A vertex another chunk can hold lies on a face its own chunk leaves open
// (face_matching.h): only those are looked up, by key, in a map of the
// vertices seen on earlier chunks' open faces; every other vertex is new.
// The map holds the vertices of open faces, not the mesh: the chunks' seams.
// Export numbers a file's points this way; a dataset of parts (one
// numbering over many files) and a boundary extraction start from it too.
//
// Contract: number(chunk, k, global, new_point) sets global[i] for every
// vertex i of chunk k and calls new_point(i) for each vertex that gets a new
// number, in increasing order of those numbers (0, 1, ...: the caller writes
// the point then). Chunks are numbered in the order given. A key met again
// with another position (a key collision, or a crafted file) is a
// FormatError naming the file, the chunk and the vertex: never a merge. So is
// a chunk whose faces do not match (run verify). Thread safety: one object
// per sequence, used by one thread (find_seam: any thread, a scratch each).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <unordered_map>
#include <vector>

#include "tetstream/core/error.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/vertex.h"
#include "tetstream/stream/face_matching.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {

class CrossChunkNumbering {
public:
    /// `file` names the chunks' file in errors, `point` what is numbered
    /// ("vertex"; the iso-surface numbers "cut point"s).
    explicit CrossChunkNumbering(std::string file, std::string point = "vertex")
        : file_(std::move(file)), point_(std::move(point)) {}

    template <class NewPoint>
    void number(const ChunkData& c, std::uint64_t chunk, std::vector<std::uint64_t>& global, NewPoint&& new_point);

    /// The two halves of number, for a pipeline (chunk_pipeline.h): find
    /// chunk k's seam vertices (on_seam[i] = 1 where vertex i lies on a face
    /// the chunk leaves open) on any thread, with a scratch of that thread;
    /// then number them with the seam in chunk order, on one thread.
    static void find_seam(const ChunkData& c, std::uint64_t chunk, const std::string& file, FaceMatchScratch& scratch,
                          std::vector<std::uint8_t>& on_seam);
    template <class NewPoint>
    void number_with_seam(const ChunkData& c, std::uint64_t chunk, const std::vector<std::uint8_t>& on_seam,
                          std::vector<std::uint64_t>& global, NewPoint&& new_point);
    /// number_with_seam for any `count` points of a chunk, point i known by
    /// key_of(i) at position_of(i) (the iso-surface's cut points).
    template <class KeyOf, class PositionOf, class NewPoint>
    void number_points(std::size_t count, KeyOf&& key_of, PositionOf&& position_of, std::uint64_t chunk,
                       const std::vector<std::uint8_t>& on_seam, std::vector<std::uint64_t>& global,
                       NewPoint&& new_point);

    /// Numbers given so far: the next new vertex gets this one.
    std::uint64_t point_count() const { return points_; }
    /// Vertices found again in a later chunk (numbered once, held by both).
    std::uint64_t shared_points() const { return shared_points_; }
    /// Entries of the map of seam vertices: its peak is the memory bound.
    std::size_t seam_vertices() const { return seam_.size(); }

private:
    struct SeamPoint {
        std::uint64_t index;
        Vec3 position;
    };
    [[noreturn]] void collision(std::uint64_t chunk, std::size_t i, const Vec3& here, const Vec3& earlier) const;

    std::string file_, point_;
    std::unordered_map<VertexKey, SeamPoint, VertexKeyHash> seam_;
    std::vector<std::uint8_t> on_seam_;
    FaceMatchScratch scratch_;
    std::uint64_t points_ = 0, shared_points_ = 0;
};

// ---------------------------------------------------------------------------

template <class NewPoint>
void CrossChunkNumbering::number(const ChunkData& c, std::uint64_t chunk, std::vector<std::uint64_t>& global,
                                 NewPoint&& new_point) {
    find_seam(c, chunk, file_, scratch_, on_seam_);
    number_with_seam(c, chunk, on_seam_, global, new_point);
}

inline void CrossChunkNumbering::find_seam(const ChunkData& c, std::uint64_t chunk, const std::string& file,
                                           FaceMatchScratch& scratch, std::vector<std::uint8_t>& on_seam) {
    on_seam.assign(c.vertices.size(), 0);
    std::uint64_t interior = 0;
    match_chunk_faces(
        c, scratch,
        [&](std::uint32_t t, std::uint8_t f, bool) {
            for (int i = 0; i < 3; ++i)
                on_seam[c.tets[t].v[kTetFaceCorners[f][i]]] = 1;
        },
        [&](const std::string& msg) {
            throw FormatError(file + ": chunk " + std::to_string(chunk) + ": " + msg + " (run tetstream verify)");
        },
        interior);
}

template <class NewPoint>
void CrossChunkNumbering::number_with_seam(const ChunkData& c, std::uint64_t chunk,
                                           const std::vector<std::uint8_t>& on_seam,
                                           std::vector<std::uint64_t>& global, NewPoint&& new_point) {
    number_points(
        c.vertices.size(), [&](std::size_t i) -> const VertexKey& { return c.vertices[i].key; },
        [&](std::size_t i) -> const Vec3& { return c.vertices[i].position; }, chunk, on_seam, global, new_point);
}

template <class KeyOf, class PositionOf, class NewPoint>
void CrossChunkNumbering::number_points(std::size_t count, KeyOf&& key_of, PositionOf&& position_of,
                                        std::uint64_t chunk, const std::vector<std::uint8_t>& on_seam,
                                        std::vector<std::uint64_t>& global, NewPoint&& new_point) {
    global.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
        if (on_seam[i]) {
            const Vec3& position = position_of(i);
            auto [it, inserted] = seam_.try_emplace(key_of(i), SeamPoint{points_, position});
            if (!inserted) {
                if (it->second.position != position) collision(chunk, i, position, it->second.position);
                global[i] = it->second.index;
                ++shared_points_;
                continue;
            }
        }
        global[i] = points_++;
        new_point(i);
    }
}

inline void CrossChunkNumbering::collision(std::uint64_t chunk, std::size_t i, const Vec3& here,
                                           const Vec3& earlier) const {
    char text[400];
    std::snprintf(text, sizeof text,
                  ": chunk %llu, %s %zu is at (%.17g %.17g %.17g), but an earlier chunk has its key at "
                  "(%.17g %.17g %.17g)",
                  static_cast<unsigned long long>(chunk), point_.c_str(), i, here[0], here[1], here[2], earlier[0],
                  earlier[1], earlier[2]);
    throw FormatError(file_ + text + ": two points share a key (run tetstream verify)");
}

}  // namespace tetstream
