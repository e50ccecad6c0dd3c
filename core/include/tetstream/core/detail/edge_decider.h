// tetstream — the engine's split decisions: the edge rules of RefineLimits
// applied around the criterion, two edges at a time and without branches,
// and the direct-mapped cache of the criterion's answers. Every decision is
// a function of the edge alone (docs/algorithm.md): the rules read integer
// bits and squared lengths, the cache returns what the criterion said.
// One EdgeDecider per refine() call, local to it.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "tetstream/core/criterion.h"
#include "tetstream/core/edge_order.h"
#include "tetstream/core/refine_limits.h"
#include "tetstream/core/vertex.h"

namespace tetstream::detail {

/// Direct-mapped cache of criterion answers keyed by edge. The tag is a
/// symmetric function of the endpoint keys (xor of the low words, sum of the
/// high words with the decision in its lowest bit), so no sorting is needed;
/// two distinct edges share a tag with probability about 2^-127, the order of
/// a key collision. An empty slot holds t0 = 0, t1 = all ones, which a real
/// edge matches only if its keys' low words are equal and their high words
/// sum to all ones (or one less): the same 2^-127.
class EdgeDecisionCache {
public:
    /// 32 bytes: the tag, and the value an EdgeValueCriterion keeps for
    /// the edge's midpoint (unused otherwise).
    struct alignas(32) Entry {
        std::uint64_t t0, t1;
        double kept;
    };
    explicit EdgeDecisionCache(std::uint32_t bits)
        : mask_(bits ? (std::uint64_t(1) << bits) - 1 : 0), entries_(bits ? new Entry[mask_ + 1] : nullptr) {
        for (std::uint64_t i = 0; bits && i <= mask_; ++i)
            entries_[i] = {0, ~std::uint64_t(0), 0.0};
    }
    Entry* entries() const { return entries_.get(); }
    std::uint64_t mask() const { return mask_; }

private:
    std::uint64_t mask_;
    std::unique_ptr<Entry[]> entries_;
};

/// Split decisions for one refine() call: the edge rules, the cache, the
/// criterion, with the counters in locals (the compiler cannot keep members
/// in registers across stores into vertices, which are also 64-bit words).
template <class Criterion>
struct EdgeDecider {
    /// The criterion keeps a value per edge: decided edges leave theirs in kept[].
    static constexpr bool kKeepsValues = EdgeValueCriterion<Criterion>;

    Criterion& criterion;
    std::uint32_t max_level;
    double min_length2;
    double max_length2;
    bool has_max_length;
    std::int32_t shape_slack2;  ///< twice_shape_slack
    EdgeDecisionCache::Entry* cache;
    std::uint64_t cache_mask;
    std::uint64_t decisions = 0;
    std::uint64_t evaluations = 0;
    std::uint64_t cache_hits = 0;
    /// kKeepsValues: kept[i] is the value kept for edge i of the last call
    /// that split it (NaN: none, the midpoint samples itself).
    std::array<double, 32> kept;

    EdgeDecider(Criterion& c, const RefineLimits& limits, const EdgeDecisionCache& edge_cache)
        : criterion(c),
          max_level(limits.max_level),
          min_length2(limits.min_length * limits.min_length),
          max_length2(limits.max_length * limits.max_length),
          has_max_length(!std::isinf(limits.max_length)),
          shape_slack2(twice_shape_slack(limits.shape_slack)),
          cache(edge_cache.entries()),
          cache_mask(edge_cache.mask()) {}

    /// The criterion's answer for (a, b); `value` receives the value it
    /// keeps for the edge (kKeepsValues only).
    bool evaluate(const Vertex& a, const Vertex& b, [[maybe_unused]] double& value) {
        ++evaluations;
        const Vertex* lo = &a;
        const Vertex* hi = &b;
        if constexpr (!SymmetricCriterion<Criterion>) {
            const CanonicalEdge edge = canonical_edge(a, b);
            lo = edge.lo;
            hi = edge.hi;
        }
        if constexpr (kKeepsValues)
            return static_cast<bool>(criterion.decide(*lo, *hi, value));
        else
            return static_cast<bool>(criterion(*lo, *hi));
    }

    /// evaluate() for a cache miss, out of line: the probe, inlined into
    /// the engine, stays small.
    [[gnu::noinline]] bool evaluate_missed(const Vertex& a, const Vertex& b, double& value) {
        return evaluate(a, b, value);
    }

    /// The criterion's answer for an edge the rules leave open, through the
    /// cache unless the criterion is cheaper than a lookup; `value` as for
    /// evaluate, from the cache on a hit.
    [[gnu::always_inline]] bool ask(const Vertex& a, const Vertex& b, double& value) {
        if constexpr (CheaperThanEdgeCache<Criterion>) return evaluate(a, b, value);
        if (!cache) return evaluate(a, b, value);
        const std::uint64_t t0 = a.key.lo ^ b.key.lo;
        const std::uint64_t t1 = (a.key.hi + b.key.hi) & ~std::uint64_t(1);
        EdgeDecisionCache::Entry& e = cache[(t0 ^ (t0 >> 29)) & cache_mask];
        if (e.t0 == t0 && (e.t1 & ~std::uint64_t(1)) == t1) {
            ++cache_hits;
            if constexpr (kKeepsValues) value = e.kept;
            return e.t1 & 1u;
        }
        const bool split = evaluate_missed(a, b, value);
        e.t0 = t0;
        e.t1 = t1 | std::uint64_t(split);
        if constexpr (kKeepsValues) e.kept = value;
        return split;
    }

    /// What the rules say of edges (*at[edge[i][0]], *at[edge[i][1]]), i < n:
    /// bit i of `open` set iff edge i is below the level limit and longer
    /// than the minimum length, of `forced` iff it is open and longer than
    /// the maximum length (it splits, the criterion unasked); the criterion
    /// may split the open edges the shape rule allows (`askable`).
    /// Without branches, two edges at a time: the outcomes are coin tosses
    /// to a branch predictor. `level_below` tells that every endpoint is
    /// below max_level, so the level rule need not be checked edge by edge.
    struct RuleMasks {
        std::uint32_t open;
        std::uint32_t forced;
        std::uint32_t askable;
    };

    /// The rules for one pair of edges: bits 0 and 1 of open (longer than
    /// the minimum), forced (longer than the maximum) and refused (by the
    /// shape rule), level rule aside.
    struct PairRules {
        std::uint32_t open, forced, refused;
    };
    [[gnu::always_inline]] PairRules pair_rules(const Vertex& a0, const Vertex& b0, const Vertex& a1,
                                                const Vertex& b1) const {
#if defined(__SSE2__)
        const __m128d length2 = squared_length_lanes(a0, b0, a1, b1);
        // The exponents, 0..2047, in the low 32 bits of each 64-bit lane,
        // against min(size a, size b) + 2 slack: signed 32-bit compares,
        // their results copied to the lanes' sign bits for movemask.
        const __m128i exponent = _mm_srli_epi64(_mm_castpd_si128(length2), 52);
        const __m128i limit = _mm_set_epi64x(size_limit(a1, b1), size_limit(a0, b0));
        const __m128i above = _mm_shuffle_epi32(_mm_cmpgt_epi32(exponent, limit), _MM_SHUFFLE(2, 2, 0, 0));
        return {static_cast<std::uint32_t>(_mm_movemask_pd(_mm_cmpgt_pd(length2, _mm_set1_pd(min_length2)))),
                static_cast<std::uint32_t>(_mm_movemask_pd(_mm_cmpgt_pd(length2, _mm_set1_pd(max_length2)))),
                static_cast<std::uint32_t>(_mm_movemask_pd(_mm_castsi128_pd(above)))};
#else
        const PairRules r0 = single_rules(a0, b0), r1 = single_rules(a1, b1);
        return {r0.open | r1.open << 1, r0.forced | r1.forced << 1, r0.refused | r1.refused << 1};
#endif
    }
    [[gnu::always_inline]] PairRules single_rules(const Vertex& a, const Vertex& b) const {
        const double length2 = squared_length(a, b);
        return {static_cast<std::uint32_t>(length2 > min_length2), static_cast<std::uint32_t>(length2 > max_length2),
                static_cast<std::uint32_t>(shape_rule_refuses(a, b, length2, shape_slack2))};
    }
    [[gnu::always_inline]] std::int64_t size_limit(const Vertex& a, const Vertex& b) const {
        return (a.size_exponent < b.size_exponent ? a.size_exponent : b.size_exponent) + shape_slack2;
    }

    template <class EdgeList>
    [[gnu::always_inline]] RuleMasks rule_masks(const Vertex* const* at, const EdgeList& edge, int n,
                                                bool level_below) const {
        std::uint32_t open = 0, forced = 0, refused = 0;
        int i = 0;
        for (; i + 1 < n; i += 2) {
            const PairRules r = pair_rules(*at[edge[i][0]], *at[edge[i][1]], *at[edge[i + 1][0]], *at[edge[i + 1][1]]);
            open |= r.open << i;
            forced |= r.forced << i;
            refused |= r.refused << i;
        }
        if (i < n) {
            const PairRules r = single_rules(*at[edge[i][0]], *at[edge[i][1]]);
            open |= r.open << i;
            forced |= r.forced << i;
            refused |= r.refused << i;
        }
        return finish_masks(at, edge, n, level_below, open, forced, refused);
    }

    template <class EdgeList>
    [[gnu::always_inline]] RuleMasks finish_masks(const Vertex* const* at, const EdgeList& edge, int n,
                                                  bool level_below, std::uint32_t open, std::uint32_t forced,
                                                  std::uint32_t refused) const {
        if (!level_below) open &= level_open(at, edge, n);
        forced &= open & (std::uint32_t(0) - static_cast<std::uint32_t>(has_max_length));
        return {open, forced, open & ~refused & ~forced};
    }

    /// Bit i set iff edge i is below the level limit.
    template <class EdgeList>
    [[gnu::always_inline]] std::uint32_t level_open(const Vertex* const* at, const EdgeList& edge, int n) const {
        std::uint32_t open = 0;
        for (int i = 0; i < n; ++i) {
            const Vertex& a = *at[edge[i][0]];
            const Vertex& b = *at[edge[i][1]];
            open |= static_cast<std::uint32_t>((a.level > b.level ? a.level : b.level) < max_level) << i;
        }
        return open;
    }

    /// Decides the edges (*at[edge[i][0]], *at[edge[i][1]]),
    /// i < n; bit i of the result is set iff edge i splits. The rules are
    /// applied to all edges first (rule_masks); only the open ones that no
    /// rule forces go on to the criterion, except for a
    /// PairDecidingCriterion (decide_all_in_pairs).
    template <class EdgeList>
    [[gnu::always_inline]] std::uint32_t operator()(const Vertex* const* at, const EdgeList& edge, int n,
                                                    bool level_below) {
        decisions += static_cast<std::uint64_t>(n);
        if constexpr (PairDecidingCriterion<Criterion>) return decide_all_in_pairs(at, edge, n, level_below);
        const RuleMasks rules = rule_masks(at, edge, n, level_below);
        // Forced splits are rare (a maximum length): a branch that predicts well.
        for (std::uint32_t rest = rules.forced; rest != 0; rest &= rest - 1) [[unlikely]]
            kept[std::countr_zero(rest)] = std::numeric_limits<double>::quiet_NaN();  // not asked: no value
        std::uint32_t decided = rules.forced;
        // The criterion's answers are coin tosses too: OR them in.
        for (std::uint32_t rest = rules.askable; rest != 0; rest &= rest - 1) {
            const int i = std::countr_zero(rest);
            decided |= static_cast<std::uint32_t>(ask(*at[edge[i][0]], *at[edge[i][1]], kept[i])) << i;
        }
        return decided;
    }

    /// The decisions of operator() for edges the criterion is known not to
    /// split: only the forcing rules split them, and they keep no value.
    template <class EdgeList>
    std::uint32_t by_rules_alone(const Vertex* const* at, const EdgeList& edge, int n, bool level_below) {
        decisions += static_cast<std::uint64_t>(n);
        if (!has_max_length) return 0;
        const std::uint32_t decided = rule_masks(at, edge, n, level_below).forced;
        for (std::uint32_t rest = decided; rest != 0; rest &= rest - 1)
            kept[std::countr_zero(rest)] = std::numeric_limits<double>::quiet_NaN();  // not asked: no value
        return decided;
    }

    /// For a PairDecidingCriterion: the criterion on every edge, two at a
    /// time, and the rules ORed and ANDed in, with no branch on any answer.
    /// The rules run in the same pass (rule_masks), so the compiler loads
    /// each pair's endpoints once for both.
    template <class EdgeList>
    [[gnu::always_inline]] std::uint32_t decide_all_in_pairs(const Vertex* const* at, const EdgeList& edge, int n,
                                                             bool level_below) {
        evaluations += static_cast<std::uint64_t>(n);
        std::uint32_t said = 0, open = 0, forced = 0;
        int i = 0;
#if defined(__SSE2__)
        const __m128d min2 = _mm_set1_pd(min_length2), max2 = _mm_set1_pd(max_length2);
#endif
        for (; i + 1 < n; i += 2) {
            const Vertex& a0 = *at[edge[i][0]];
            const Vertex& b0 = *at[edge[i][1]];
            const Vertex& a1 = *at[edge[i + 1][0]];
            const Vertex& b1 = *at[edge[i + 1][1]];
            said |= static_cast<std::uint32_t>(criterion.decide_pair(a0, b0, a1, b1)) << i;
#if defined(__SSE2__)
            const __m128d length2 = squared_length_lanes(a0, b0, a1, b1);
            open |= static_cast<std::uint32_t>(_mm_movemask_pd(_mm_cmpgt_pd(length2, min2))) << i;
            forced |= static_cast<std::uint32_t>(_mm_movemask_pd(_mm_cmpgt_pd(length2, max2))) << i;
#else
            const PairRules r = pair_rules(a0, b0, a1, b1);
            open |= r.open << i;
            forced |= r.forced << i;
#endif
        }
        if (i < n) {
            const Vertex& a = *at[edge[i][0]];
            const Vertex& b = *at[edge[i][1]];
            said |= static_cast<std::uint32_t>(static_cast<bool>(criterion(a, b))) << i;
            const PairRules r = single_rules(a, b);
            open |= r.open << i;
            forced |= r.forced << i;
        }
        const RuleMasks rules = finish_masks(at, edge, n, level_below, open, forced, 0);
        // The shape rule only for the edges the criterion would split, a
        // few in ten: cheaper one by one than for every edge in the lanes.
        std::uint32_t split = rules.askable & said;
        for (std::uint32_t rest = split; rest != 0; rest &= rest - 1) {
            const int k = std::countr_zero(rest);
            const Vertex& a = *at[edge[k][0]];
            const Vertex& b = *at[edge[k][1]];
            if (shape_rule_refuses(a, b, squared_length(a, b), shape_slack2)) split &= ~(1u << k);
        }
        return rules.forced | split;
    }
};

inline void check_limits(const RefineLimits& limits) {
    if (limits.edge_cache_bits > 24)
        throw RefineError("edge_cache_bits " + std::to_string(limits.edge_cache_bits) + " exceeds 24");
    if (limits.max_level > kLevelCeiling)
        throw RefineError("max_level " + std::to_string(limits.max_level) + " exceeds the ceiling " +
                          std::to_string(kLevelCeiling));
    if (!(limits.min_length >= 0.0) || std::isinf(limits.min_length))
        throw RefineError("min_length must be finite and non-negative");
    if (!(limits.max_length > 0.0)) throw RefineError("max_length must be positive (infinity: no limit)");
    if (limits.shape_slack > kMaxShapeSlack && limits.shape_slack != kNoShapeRule)
        throw RefineError("shape_slack " + std::to_string(limits.shape_slack) + " exceeds " +
                          std::to_string(kMaxShapeSlack));
}

}  // namespace tetstream::detail
