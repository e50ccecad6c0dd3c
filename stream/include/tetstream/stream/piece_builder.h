// tetstream — collects leaves into a bounded output piece.
//
// A leaf sink for TetRefiner: each leaf's vertices are deduplicated by
// canonical key within the piece (a vertex shared by several leaves is
// stored once), its origin and the faces of the origin it lies on are
// recorded, and the caller flushes the piece when full() says so. Memory is
// bounded by the byte budget, whatever one input tetrahedron produces.
//
// Thread safety: one builder per thread.
#pragma once

#include <bit>
#include <cstdint>
#include <vector>

#include "tetstream/core/topology.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {

class PieceBuilder {
public:
    /// `budget_bytes`: flush threshold on the encoded size of the piece.
    PieceBuilder(std::uint32_t attribute_count, std::uint64_t budget_bytes)
        : vertex_bytes_(vertex_record_bytes(attribute_count)), budget_(budget_bytes) {
        const std::uint64_t most_vertices = budget_ / vertex_bytes_ + 8;
        slots_.assign(std::bit_ceil(2 * most_vertices), kEmpty);
        mask_ = slots_.size() - 1;
    }

    /// Origin of the leaves that follow: index of the input tetrahedron in
    /// its chunk.
    void set_origin(std::uint32_t origin) { origin_ = origin; }

    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        const Vertex* v[4] = {&a, &b, &c, &d};
        TetRecord t;
        for (int k = 0; k < 4; ++k)
            t.v[k] = intern(*v[k]);
        t.origin = origin_;
        t.faces = 0;
        for (int f = 0; f < 4; ++f) {
            // Face f is opposite vertex f; it lies on the input face its three
            // vertices share (at most one for a non-degenerate leaf).
            const std::uint32_t common = v[kTetFaceCorners[f][0]]->input_faces & v[kTetFaceCorners[f][1]]->input_faces &
                                         v[kTetFaceCorners[f][2]]->input_faces;
            const std::uint16_t code = common ? static_cast<std::uint16_t>(std::countr_zero(common)) : kInteriorFace;
            t.faces |= static_cast<std::uint16_t>(code << (4 * f));
        }
        piece_.tets.push_back(t);
    }

    bool full() const {
        return piece_.vertices.size() * vertex_bytes_ + piece_.tets.size() * kTetRecordBytes >= budget_ ||
               piece_.vertices.size() + 4 >= slots_.size() / 2;
    }
    bool empty() const { return piece_.tets.empty(); }
    ChunkData& piece() { return piece_; }

    /// Forgets the piece's contents (keeps capacity) and sets its identity.
    void reset(std::uint64_t source_chunk, std::uint64_t sequence) {
        piece_.clear();
        piece_.source_chunk = source_chunk;
        piece_.sequence = sequence;
        std::fill(slots_.begin(), slots_.end(), kEmpty);
    }

private:
    static constexpr std::uint32_t kEmpty = 0xFFFFFFFFu;

    std::uint32_t intern(const Vertex& v) {
        std::uint64_t i = key_hash(v.key) & mask_;
        while (true) {
            const std::uint32_t s = slots_[i];
            if (s == kEmpty) break;
            if (piece_.vertices[s].key == v.key) return s;
            i = (i + 1) & mask_;
        }
        const auto index = static_cast<std::uint32_t>(piece_.vertices.size());
        slots_[i] = index;
        Vertex& stored = piece_.vertices.emplace_back(v);
        stored.input_faces = 0;  // relative to the origin; recorded per face in TetRecord::faces
        return index;
    }

    std::uint64_t vertex_bytes_;
    std::uint64_t budget_;
    std::vector<std::uint32_t> slots_;
    std::uint64_t mask_ = 0;
    std::uint32_t origin_ = 0;
    ChunkData piece_;
};

}  // namespace tetstream
