// tetstream — vertices and their canonical identity.
//
// Implements the vertex model of Ruprecht & Müller, "A Scheme for Edge-based
// Adaptive Tetrahedron Subdivision" (1998): every vertex is either an input
// vertex or the midpoint of exactly one edge, and everything about a midpoint
// (position, identity, level, which input faces it lies on) is a function of
// that edge's two endpoints alone. Two tetrahedra that create the same
// midpoint therefore create the same vertex, bit for bit.
//
// Contract:
// - Input vertices get their identity from their global index
//   (input_vertex_key): distinct indices give distinct keys (the mapping is a
//   bijection on each 64-bit lane).
// - A midpoint's identity is midpoint_key(lo, hi) of its endpoints' keys in
//   canonical order (lo < hi). It is a 128-bit compression; docs/algorithm.md
//   gives the collision bound and how verify/export detect a collision.
// - Positions are midpoint = 0.5 * (lo + hi), computed by make_midpoint only.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>

#include "tetstream/core/geometry.h"

namespace tetstream {

/// 128-bit canonical identity of a vertex.
struct VertexKey {
    std::uint64_t hi = 0;
    std::uint64_t lo = 0;

    friend constexpr bool operator==(const VertexKey&, const VertexKey&) = default;
    friend constexpr bool operator<(const VertexKey& a, const VertexKey& b) {
        // One 128-bit comparison (compare, subtract with borrow): branch-free,
        // as the engine orders every edge it decides and the outcome is a
        // coin toss the branch predictor cannot learn.
        using Wide = unsigned __int128;
        return (Wide(a.hi) << 64 | a.lo) < (Wide(b.hi) << 64 | b.lo);
    }
};

/// The one hash of a vertex key for the tables that look vertices up (a
/// piece's vertex interning, export's shared points, the face maps of
/// verify and export). A key is already a mixed 128-bit value (fmix64
/// outputs, midpoint_key), so folding its words is enough; tables take the
/// low bits.
inline std::uint64_t key_hash(const VertexKey& k) {
    return k.lo ^ std::rotl(k.hi, 29);
}
struct VertexKeyHash {
    std::size_t operator()(const VertexKey& k) const { return static_cast<std::size_t>(key_hash(k)); }
};

/// Number of scalar attributes a vertex can carry (sampled field values).
inline constexpr int kMaxVertexAttributes = 4;

/// Vertex::input_faces: the bits of the input tetrahedron's faces.
inline constexpr std::uint16_t kInputFaceBits = 0xFu;
/// Vertex::input_faces: descends from no face or inner point.
inline constexpr std::uint16_t kNoSteinerAncestor = 0x10u;
/// Vertex::input_faces of corner i of the input tetrahedron.
constexpr std::uint16_t input_corner_faces(int i) {
    return static_cast<std::uint16_t>((kInputFaceBits & ~(1u << i)) | kNoSteinerAncestor);
}

/// size_exponent of an input vertex: above every exponent a double has.
inline constexpr std::int16_t kInputSizeExponent = 0x7FFF;

/// The biased binary exponent of a non-negative double (0 for zero and
/// subnormals, 2047 for infinity): exact integer bits, no rounding.
inline std::int16_t biased_exponent(double x) {
    return static_cast<std::int16_t>(std::bit_cast<std::uint64_t>(x) >> 52 & 0x7FFu);
}

/// A vertex of an input or refined mesh. Plain data, 80 bytes.
struct Vertex {
    std::array<double, 3> position{};
    VertexKey key{};
    /// 0 for input vertices of a first refinement; a midpoint has
    /// max(level a, level b) + 1. Levels survive a round trip through a file,
    /// so a refined mesh can be refined again under the same level limit.
    std::uint32_t level = 0;
    /// Bit f set (f < 4, kInputFaceBits): the vertex lies on face f (the
    /// face opposite corner f) of the input tetrahedron being refined. A
    /// corner i lies on every face but face i; a midpoint on the faces both
    /// endpoints lie on. Bit 4 (kNoSteinerAncestor): the vertex descends from
    /// no face or inner point (inner_points.h): set on the corners with the
    /// face bits, kept by a midpoint of two such, clear on a Steiner point.
    std::uint16_t input_faces = 0;
    /// The size the refinement has earned at this vertex, for the shape
    /// rule (docs/algorithm.md), as a biased binary exponent of a squared
    /// length: kInputSizeExponent (no bound) for an input vertex; for a
    /// midpoint of (a, b), min(size a, size b, exponent of |b - a|^2) - 2,
    /// i.e. half the shortest edge it descends through, halved again for
    /// every midpoint between. A function of the vertex's edge alone.
    std::int16_t size_exponent = kInputSizeExponent;
    /// Sampled values, filled by a sampling criterion (see criterion.h).
    std::array<double, kMaxVertexAttributes> attributes{};
};

namespace detail {

constexpr std::uint64_t fmix64(std::uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ULL;
    k ^= k >> 33;
    return k;
}

constexpr std::uint64_t mum(std::uint64_t a, std::uint64_t b) {
    const unsigned __int128 r = static_cast<unsigned __int128>(a) * b;
    return static_cast<std::uint64_t>(r) ^ static_cast<std::uint64_t>(r >> 64);
}

}  // namespace detail

/// Identity of input vertex number `global_index`. Bijective on each lane, so
/// distinct indices never collide; the two lanes use unrelated constants so
/// that no input key looks like a structured midpoint key.
constexpr VertexKey input_vertex_key(std::uint64_t global_index) {
    return {detail::fmix64(global_index ^ 0x9e3779b97f4a7c15ULL),
            detail::fmix64(global_index ^ 0x2545f4914f6cdd1dULL) ^ 0x5bd1e9955bd1e995ULL};
}

/// Identity of the midpoint of the edge (lo, hi); requires lo < hi.
/// Two independent 64x64->128-bit multiply-folds, each over one word of
/// each endpoint, then a third that entangles both lanes: every output bit
/// depends on all 256 input bits. Not symmetric, hence the canonical order.
constexpr VertexKey midpoint_key(const VertexKey& lo, const VertexKey& hi) {
    const std::uint64_t x = detail::mum(lo.hi ^ 0xa0761d6478bd642fULL, hi.lo ^ 0xe7037ed1a0b428dbULL);
    const std::uint64_t y = detail::mum(lo.lo ^ 0x8ebc6af09c88c6e3ULL, hi.hi ^ 0x589965cc75374cc3ULL);
    const std::uint64_t z = detail::mum(x ^ 0x1d8e4e27c47d124fULL, y ^ 0xd6e8feb86659fd93ULL);
    return {z, x + (y << 31 | y >> 33) + 0x632be59bd9b4e019ULL};
}

/// An input vertex: position, identity from its global index, level 0 unless
/// the input says otherwise.
inline Vertex make_input_vertex(const std::array<double, 3>& position, std::uint64_t global_index,
                                std::uint32_t level = 0) {
    Vertex v;
    v.position = position;
    v.key = input_vertex_key(global_index);
    v.level = level;
    return v;
}

/// The endpoints of edge (a, b) in canonical key order, (lo, hi), chosen
/// without a branch: which endpoint comes first is a coin toss to a branch
/// predictor, and the engine orders every edge it evaluates or splits.
struct CanonicalEdge {
    const Vertex* lo;
    const Vertex* hi;
};
inline CanonicalEdge canonical_edge(const Vertex& a, const Vertex& b) {
    const std::uintptr_t pa = reinterpret_cast<std::uintptr_t>(&a), pb = reinterpret_cast<std::uintptr_t>(&b);
    const std::uintptr_t swap = (pa ^ pb) & (std::uintptr_t(0) - std::uintptr_t(b.key < a.key));
    return {reinterpret_cast<const Vertex*>(pa ^ swap), reinterpret_cast<const Vertex*>(pb ^ swap)};
}

/// The midpoint of edge (a, b), independent of argument order: endpoints are
/// put in canonical key order first, so every tetrahedron sharing the edge
/// computes the same bits. Attributes are interpolated linearly, the mean
/// of the endpoints' (a sampling criterion then overwrites those it
/// samples): a field carried from the input (a linear one exactly, up to
/// rounding) has the same bits at a midpoint from every side.
/// Bit-identity across call sites relies on no floating-point contraction:
/// the core target adds -ffp-contract=off to everything that links it.
inline void make_midpoint(const Vertex& a, const Vertex& b, Vertex& out) {
    const CanonicalEdge edge = canonical_edge(a, b);
    const Vertex& lo = *edge.lo;
    const Vertex& hi = *edge.hi;
    // The position is symmetric in (a, b) anyway (IEEE addition commutes);
    // the key is not, hence the canonical order.
    for (int i = 0; i < 3; ++i)
        out.position[i] = 0.5 * (lo.position[i] + hi.position[i]);
    out.key = midpoint_key(lo.key, hi.key);
    out.level = (lo.level > hi.level ? lo.level : hi.level) + 1;
    out.input_faces = lo.input_faces & hi.input_faces;
    const std::int16_t own = biased_exponent(squared_distance(lo.position, hi.position));
    const std::int16_t ends = lo.size_exponent < hi.size_exponent ? lo.size_exponent : hi.size_exponent;
    out.size_exponent = static_cast<std::int16_t>((own < ends ? own : ends) - 2);
    for (std::size_t i = 0; i < kMaxVertexAttributes; ++i)
        out.attributes[i] = 0.5 * (lo.attributes[i] + hi.attributes[i]);
}

}  // namespace tetstream

namespace tetstream {
static_assert(sizeof(Vertex) == 80, "a vertex is 80 bytes: the pool, the pieces and the cache lines assume it");
}  // namespace tetstream
