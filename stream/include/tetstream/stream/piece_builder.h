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

#include <algorithm>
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
        most_slots_ = std::bit_ceil(2 * most_vertices);
        slots_.assign(std::min<std::uint64_t>(most_slots_, kFirstSlots), kEmpty);
        mask_ = slots_.size() - 1;
    }

    /// Origin of the leaves that follow: index of the input tetrahedron in
    /// its chunk, and for a tagged output the tags its leaves inherit
    /// (inherited_tags, tets_file.h; origin set to `origin`).
    void set_origin(std::uint32_t origin, const OriginTags* tags = nullptr) {
        origin_ = origin;
        tagged_ = tags != nullptr;
        if (tagged_) tags_ = *tags;
        entry_pending_ = tagged_;
    }

    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        const Vertex* v[4] = {&a, &b, &c, &d};
        // The origin's entry with its first leaf in this piece: a piece
        // lists exactly the origins it holds, whatever came before it.
        if (entry_pending_) {
            piece_.origins.push_back(tags_);
            entry_pending_ = false;
        }
        // Built in place: a record assembled on the stack with stores of
        // mixed widths, then copied, would be reloaded with wider loads
        // than its stores, which the store buffer cannot forward.
        TetRecord& t = piece_.tets.emplace_back();
        for (int k = 0; k < 4; ++k)
            t.v[k] = intern(*v[k]);
        t.origin = origin_;
        std::uint16_t faces = 0;
        for (int f = 0; f < 4; ++f) {
            // Face f is opposite vertex f; it lies on the input face its three
            // vertices share (at most one for a non-degenerate leaf).
            const std::uint32_t common = v[kTetFaceCorners[f][0]]->input_faces & v[kTetFaceCorners[f][1]]->input_faces &
                                         v[kTetFaceCorners[f][2]]->input_faces & kInputFaceBits;
            const std::uint16_t code = common ? static_cast<std::uint16_t>(std::countr_zero(common)) : kInteriorFace;
            faces |= static_cast<std::uint16_t>(code << (4 * f));
        }
        t.faces = faces;
    }

    bool full() const {
        return piece_.vertices.size() * vertex_bytes_ + piece_.tets.size() * kTetRecordBytes >= budget_ ||
               piece_.vertices.size() + 4 >= most_slots_ / 2;
    }
    bool empty() const { return piece_.tets.empty(); }
    ChunkData& piece() { return piece_; }

    /// Forgets the piece's contents (keeps capacity) and sets its identity.
    void reset(std::uint64_t source_chunk, std::uint64_t sequence) {
        piece_.clear();
        entry_pending_ = tagged_;  // an origin cut across pieces is listed again in the next
        piece_.source_chunk = source_chunk;
        piece_.sequence = sequence;
        std::fill(slots_.begin(), slots_.end(), kEmpty);
        if (++piece_number_ == 0) {  // wrapped: entries of an old piece could match again
            std::fill(recent_.begin(), recent_.end(), Recent{});
            piece_number_ = 1;
        }
    }

private:
    static constexpr std::uint32_t kEmpty = 0xFFFFFFFFu;

    std::uint32_t intern(const Vertex& v) {
        // Depth-first refinement hands the same few vertices over and over
        // (a vertex is a corner of about twenty leaves, most of them made in
        // the splits just after it): a small direct-mapped table of recent
        // ones, in L1, answers most lookups without touching the piece's
        // hash table, whose slots are spread over megabytes at random.
        const std::uint64_t h = key_hash(v.key);
        Recent& r = recent_[h & (kRecent - 1)];
        if (r.key == v.key && r.piece == piece_number_) return r.index;
        r = {v.key, intern_slow(v, h), piece_number_};
        return r.index;
    }

    std::uint32_t intern_slow(const Vertex& v, std::uint64_t h) {
        std::uint64_t i = h & mask_;
        while (true) {
            const std::uint32_t s = slots_[i];
            if (s == kEmpty) break;
            if (piece_.vertices[s].key == v.key) return s;
            i = (i + 1) & mask_;
        }
        const auto index = static_cast<std::uint32_t>(piece_.vertices.size());
        if (index + 1 > slots_.size() / 2) {
            grow();
            i = free_slot(h);
        }
        slots_[i] = index;
        Vertex& stored = piece_.vertices.emplace_back(v);
        stored.input_faces = 0;  // relative to the origin; recorded per face in TetRecord::faces
        return index;
    }

    /// Doubles the table (at most to most_slots_, which full() keeps
    /// below half full) and places the piece's vertices again.
    void grow() {
        slots_.assign(std::min<std::uint64_t>(most_slots_, 2 * slots_.size()), kEmpty);
        mask_ = slots_.size() - 1;
        for (std::uint32_t s = 0; s < piece_.vertices.size(); ++s)
            slots_[free_slot(key_hash(piece_.vertices[s].key))] = s;
    }

    /// The first empty slot probed from hash h (linear probing).
    std::uint64_t free_slot(std::uint64_t h) const {
        std::uint64_t i = h & mask_;
        while (slots_[i] != kEmpty)
            i = (i + 1) & mask_;
        return i;
    }

    /// The table starts small enough for a core's L2 cache (new vertices
    /// land in it at random, so a table sized for the budget's worst case
    /// would miss the cache on every one) and doubles as a piece fills.
    static constexpr std::uint64_t kFirstSlots = std::uint64_t(1) << 15;

    /// An entry of the recent-vertex table: valid for the piece numbered
    /// `piece` (0: never valid).
    struct Recent {
        VertexKey key;
        std::uint32_t index = 0;
        std::uint32_t piece = 0;
    };
    static constexpr std::size_t kRecent = 1024;  // 24 KiB

    std::vector<Recent> recent_ = std::vector<Recent>(kRecent);
    std::uint32_t piece_number_ = 1;
    std::uint64_t vertex_bytes_;
    std::uint64_t budget_;
    std::vector<std::uint32_t> slots_;  ///< open addressing, linear probes: vertex index or kEmpty
    std::uint64_t most_slots_ = 0;
    std::uint64_t mask_ = 0;
    std::uint32_t origin_ = 0;
    bool tagged_ = false, entry_pending_ = false;
    OriginTags tags_;
    ChunkData piece_;
};

}  // namespace tetstream
