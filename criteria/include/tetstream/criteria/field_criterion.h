// tetstream — edge criteria sampled from OpenVDB grids.
//
// Implements the split criteria of Ruprecht & Müller (1998, §1) — implicit
// surfaces, interpolation error, deformation — and adaptation to a size
// field, each a function of the edge (a, b) and its midpoint m alone:
//   crossing  split iff sign(phi(a) - iso) != sign(phi(b) - iso)
//   surface   split iff crossing, or |phi(m) - iso| < |b - a| / 2
//             (for a signed distance: the surface comes within half an edge
//             of the midpoint, so it may enter and leave between endpoints
//             of one sign, which a sign test alone misses)
//   error     split iff |phi(m) - (phi(a) + phi(b)) / 2| > tol
//             (tol absolute, or a fraction of the field's range)
//   size      split iff |b - a| > h(m), h a target edge length (h <= 0: no split)
//   deform    split iff |D(m) - (D(a) + D(b)) / 2| > tol, D a vec3 displacement
// Several rules combine by OR; the engine's limits (min/max length, level)
// apply around them (RefineLimits).
//
// Sampling is trilinear (BoxSampler) in world space at canonically computed
// points; each vertex keeps its samples in attributes, so a decision reads
// endpoint values and samples only the midpoint. With one scalar grid the
// criterion hands that sample to the engine with its answer, which keeps it
// in its edge cache and gives it to the midpoint's vertex if the edge splits
// (EdgeValueCriterion, criterion.h); with several grids, samples are kept in
// a per-thread cache keyed by position instead. Either way the vertex the
// engine creates at a midpoint it just decided is not sampled again, nor is
// a midpoint that the tetrahedra around an edge each decide or create while
// it stays cached. Each scalar grid is sampled from its bricks (bricked_grid.h,
// laid out once, shared by copies), whose gradient bound also lets `surface`
// answer no without a sample for an edge far from the iso-value.
//
// Narrow-band level sets know distances only inside their band; outside they
// return +-background. For `surface`, an edge longer than twice the band's
// half-width whose midpoint reads the clamp asks the band itself whether the
// surface comes within half the edge (BandExterior, band_exterior.h: the
// least of |m - x_v| + |phi_v| over the band's voxels, an upper bound of the
// distance that is tight beyond the band). Only such long edges ask, and
// each costs the band voxels within its reach, so no preparation in
// proportion to the grid is needed. A clamped value of a grid that is not a
// level set (no distances to read) splits such an edge: the safe answer.
//
// Thread safety: one FieldCriterion per thread (it owns OpenVDB accessors,
// which are not thread-safe, and the sample cache); the grids are shared.
#pragma once

#include <openvdb/tools/Interpolation.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "tetstream/core/criterion.h"
#include "tetstream/core/edge_marks.h"
#include "tetstream/criteria/band_exterior.h"
#include "tetstream/criteria/bricked_grid.h"
#include "tetstream/criteria/grid_set.h"

namespace tetstream {

enum class SplitTest : std::uint8_t { crossing, surface, error, size, deform };

/// One `--split NAME[:VALUE][@GRID]` rule as written.
struct SplitRule {
    SplitTest test = SplitTest::surface;
    double value = 0.0;     ///< iso value (crossing, surface) or tolerance (error, deform)
    bool relative = false;  ///< error: VALUE was "P%": a fraction of the field's range
    std::string grid;       ///< empty: the first grid of the kind the test needs
};

/// Parses "surface", "crossing:0.5", "error:0.01@temperature", "error:2%",
/// "size@h", "deform:0.001@D". Throws GridError naming the rule.
SplitRule parse_split_rule(const std::string& text);

/// Rules resolved against the grids: which field each reads and where the
/// vertex attributes of each sampled field live.
struct FieldPlan {
    struct Rule {
        SplitTest test;
        double value;  ///< iso or absolute tolerance
        int field;     ///< index into GridSet::fields()
    };
    std::vector<Rule> rules;
    std::vector<int> sampled;                  ///< fields sampled into attributes, in slot order
    std::vector<int> slot;                     ///< slot[field]: first attribute, or -1
    std::vector<std::string> attribute_names;  ///< one per attribute
};

/// Checks each rule against the grids (type, class), assigns attribute
/// slots (a scalar takes one, a vec3 three; at most kMaxVertexAttributes).
FieldPlan plan_fields(const std::vector<SplitRule>& rules, const GridSet& grids);

namespace detail {

/// The box of four points, without branches (which of them is least on an
/// axis is a coin toss to a branch predictor).
inline void corner_box(const Vertex& c0, const Vertex& c1, const Vertex& c2, const Vertex& c3, double (&least)[3],
                       double (&most)[3]) {
#if defined(__SSE2__)
    const __m128d xy0 = _mm_loadu_pd(c0.position.data()), xy1 = _mm_loadu_pd(c1.position.data());
    const __m128d xy2 = _mm_loadu_pd(c2.position.data()), xy3 = _mm_loadu_pd(c3.position.data());
    const __m128d z0 = _mm_load_sd(&c0.position[2]), z1 = _mm_load_sd(&c1.position[2]);
    const __m128d z2 = _mm_load_sd(&c2.position[2]), z3 = _mm_load_sd(&c3.position[2]);
    _mm_storeu_pd(least, _mm_min_pd(_mm_min_pd(xy0, xy1), _mm_min_pd(xy2, xy3)));
    _mm_storeu_pd(most, _mm_max_pd(_mm_max_pd(xy0, xy1), _mm_max_pd(xy2, xy3)));
    _mm_store_sd(&least[2], _mm_min_sd(_mm_min_sd(z0, z1), _mm_min_sd(z2, z3)));
    _mm_store_sd(&most[2], _mm_max_sd(_mm_max_sd(z0, z1), _mm_max_sd(z2, z3)));
#else
    for (int axis = 0; axis < 3; ++axis) {
        least[axis] = std::min({c0.position[axis], c1.position[axis], c2.position[axis], c3.position[axis]});
        most[axis] = std::max({c0.position[axis], c1.position[axis], c2.position[axis], c3.position[axis]});
    }
#endif
}

/// The largest squared_length of the six edges of (c0, c1, c2, c3), with
/// squared_length's bits.
inline double longest_squared_edge(const Vertex& c0, const Vertex& c1, const Vertex& c2, const Vertex& c3) {
#if defined(__SSE2__)
    const __m128d most =
        _mm_max_pd(_mm_max_pd(squared_length_lanes(c0, c1, c0, c2), squared_length_lanes(c0, c3, c1, c2)),
                   squared_length_lanes(c1, c3, c2, c3));
    return std::max(_mm_cvtsd_f64(most), _mm_cvtsd_f64(_mm_unpackhi_pd(most, most)));
#else
    return std::max({squared_length(c0, c1), squared_length(c0, c2), squared_length(c0, c3), squared_length(c1, c2),
                     squared_length(c1, c3), squared_length(c2, c3)});
#endif
}

}  // namespace detail

class FieldCriterion {
public:
    /// Every test reads the edge through symmetric operations only (the
    /// midpoint, the squared length, endpoint values compared or summed), so
    /// swapped endpoints give the same bits and the engine need not order
    /// them (criterion.h; tested). Not cheaper than the edge cache: a miss
    /// samples a grid.
    static constexpr bool kSymmetric = true;

    /// Lays out each scalar grid the plan samples in bricks (BrickedGrid:
    /// time and memory of the order of the grid's own). Copies share those
    /// bricks and take accessors and a sample cache of their own, so build
    /// one criterion and copy it for each thread. The grids must not change
    /// while a criterion built from them is in use.
    FieldCriterion(const GridSet& grids, const FieldPlan& plan);
    FieldCriterion(const FieldCriterion& other);
    FieldCriterion& operator=(const FieldCriterion&) = delete;

    /// Samples every planned field at v into its attribute slots (or copies
    /// them from the sample cache: a midpoint was sampled when its edge was
    /// decided, in this tetrahedron or a neighbour).
    void sample(Vertex& v) {
        SampleCache::Entry& cached = cache_.find(v.position);
        for (int f : plan_->sampled) {
            const int slot = plan_->slot[f];
            const double* value = sampled_value(cached, f);
            for (int c = 0; c < components(f); ++c)
                v.attributes[slot + c] = value[c];
        }
    }

    /// Derived edge marks (core/edge_marks.h): an edge in the set splits as
    /// if a rule said so. Shared by the copies made after this call; null
    /// for none.
    void set_marks(std::shared_ptr<const EdgeMarks> marks) { marks_ = std::move(marks); }
    const EdgeMarks* marks() const { return marks_.get(); }

    /// The OR of the rules for edge (a, b), in either endpoint order (kSymmetric).
    bool operator()(const Vertex& a, const Vertex& b) {
        if (marks_ && marks_->contains(a, b)) [[unlikely]]
            return true;
        // The midpoint's cache entry, looked up only if a rule samples it.
        const Vec3 midpoint = midpoint_position(a, b);
        SampleCache::Entry* entry = nullptr;
        return split_by_rules(a, b, [&](int f) -> const double* {
            if (!entry) entry = &cache_.find(midpoint);
            return sampled_value(*entry, f);
        });
    }

    /// operator()'s answer, and in `kept` the sampled field's value at the
    /// midpoint when the plan samples one scalar field and the decision
    /// sampled it or the edge splits (its midpoint will need it); NaN
    /// otherwise (criterion.h: EdgeValueCriterion). The engine keeps the
    /// value with its cached decision, so this path needs no sample cache.
    bool decide(const Vertex& a, const Vertex& b, double& kept) {
        kept = std::numeric_limits<double>::quiet_NaN();
        if (marks_ && marks_->contains(a, b)) [[unlikely]]
            return true;
        if (single_surface_) return decide_surface(a, b, kept);
        return decide_by_rules(a, b, kept);
    }

    /// True only if the criterion splits none of the six edges of
    /// (c0, c1, c2, c3) (criterion.h): for a plan of one surface rule, when
    /// the corners lie on one side of the iso-value and every stencil the
    /// tetrahedron's midpoints can read holds one value (BrickedGrid::
    /// uniform_in: the box of the corners' stencil bases), so that each
    /// midpoint samples that value and the test is settled by the longest
    /// edge. The midpoints' bases lie in that box because the index
    /// coordinates are computed as sample() computes them and rounding is
    /// monotone. Far from the surface, where the bound of surface_splits
    /// cannot settle an edge (the stencils read the band's clamp), this
    /// settles most input tetrahedra: with edges longer than the band, by one
    /// BandExterior query for the corners' box at half the longest edge,
    /// which answers no only if the query of every midpoint inside at half
    /// its edge would (band_exterior.h).
    bool splits_no_edge(const Vertex& c0, const Vertex& c1, const Vertex& c2, const Vertex& c3) const {
        if (!settles_tetrahedra_ || marks_) return false;  // a mark is not in the grid
        const int s = single_slot_;
        const double iso = single_iso_;
        const bool below = c0.attributes[s] < iso;
        if (((c1.attributes[s] < iso) != below) | ((c2.attributes[s] < iso) != below) |
            ((c3.attributes[s] < iso) != below))
            return false;
        // The box of the corners' stencil bases: the corners' box, mapped
        // as sample() maps a point (monotone in each coordinate).
        const ScalarSampler& sampler = *single_sampler_;
        double least[3], most[3];
        detail::corner_box(c0, c1, c2, c3, least, most);
        int lo[3], hi[3];
        for (int axis = 0; axis < 3; ++axis) {
            const double t = sampler.translation[axis], scale = sampler.inverse_scale;
            const int from = ScalarSampler::floor_index((least[axis] - t) * scale);
            const int to = ScalarSampler::floor_index((most[axis] - t) * scale);
            lo[axis] = std::min(from, to);  // a negative scale reverses them
            hi[axis] = std::max(from, to);
        }
        double value;
        if (!sampler.bricks->uniform_in(lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], value)) return false;
        const double longest2 = detail::longest_squared_edge(c0, c1, c2, c3);
        // surface_splits with phi(m) = value; each clause grows with the
        // edge's length and the region it asks about, so the longest edge
        // and the corners' box settle all six.
        return !surface_midpoint_splits(value - iso, iso, longest2, single_field_, [&] {
            return BandExterior::Box{least[0], least[1], least[2], most[0], most[1], most[2]};
        });
    }

    /// Fills midpoint m from the value decide() kept for its edge, or
    /// samples it (sample()) if there is none.
    void sample_midpoint(Vertex& m, double kept) {
        if (single_field_ >= 0 && !std::isnan(kept))
            m.attributes[single_slot_] = kept;
        else
            sample(m);
    }

    /// Grid samples taken by this object (for benchmarks).
    std::uint64_t samples() const { return samples_; }

    /// The bricks of field f (shared by copies), or null for a vec3 field
    /// or one the plan does not sample.
    const BrickedGrid* bricks(int f) const { return bricks_[std::size_t(f)].get(); }

private:
    /// decide() for every plan but one surface rule, out of line: the
    /// one-rule path stays small enough to inline into the engine.
    [[gnu::noinline]] bool decide_by_rules(const Vertex& a, const Vertex& b, double& kept) {
        if (single_field_ < 0) return (*this)(a, b);
        const Vec3 midpoint = midpoint_position(a, b);
        bool sampled = false;
        double value[3];  // a scalar's in value[0]; sized for any field, as rules read
        auto m = [&](int f) -> const double* {
            if (!sampled) {
                sample_field(f, midpoint, value);
                sampled = true;
            }
            return value;
        };
        const bool split = split_by_rules(a, b, m);
        if (split) m(single_field_);
        if (sampled) kept = value[0];
        return split;
    }

    /// Trilinear sampling as BoxSampler does it, with fast paths for a
    /// uniform scale (+ translation) transform: from the grid's bricks where
    /// they reach (bricked_grid.h); elsewhere eight voxels in one leaf node
    /// are read straight from its buffer, eight in one tile are its value,
    /// and a stencil across blocks reads each voxel from its leaf (or tile).
    /// Every path interpolates the same eight values as BoxSampler's
    /// getValues, the same way (BoxSampler::trilinearInterpolation), so which
    /// one runs never changes a result (tested against wsSample).
    struct ScalarSampler {
        using Leaf = openvdb::DoubleTree::LeafNodeType;
        explicit ScalarSampler(const openvdb::DoubleGrid& g)
            : accessor(g.getConstAccessor()),
              sampler(accessor, g.transform()),
              fast(uniform_map(g.transform(), inverse_scale, translation)) {}
        /// True for a uniform scale (and translation), with its inverse
        /// scale and translation: the transforms the sampler applies itself.
        static bool uniform_map(const openvdb::math::Transform& xf, double& inverse_scale,
                                openvdb::Vec3d& translation) {
            if (auto m = xf.constMap<openvdb::math::UniformScaleMap>()) {
                inverse_scale = m->getInvScale()[0];
                return true;
            }
            if (auto mt = xf.constMap<openvdb::math::UniformScaleTranslateMap>()) {
                inverse_scale = mt->getInvScale()[0];
                translation = mt->getTranslation();
                return true;
            }
            return false;
        }
        /// The bricks' path inlined into the caller, the rest out of line.
        [[gnu::always_inline]] double sample(const Vec3& p) {
            if (bricks) {
                const double x = (p[0] - translation[0]) * inverse_scale;
                const double y = (p[1] - translation[1]) * inverse_scale;
                const double z = (p[2] - translation[2]) * inverse_scale;
                const int ix = floor_index(x), iy = floor_index(y), iz = floor_index(z);
                double bricked;
                if (bricks->sample(ix, iy, iz, x - ix, y - iy, z - iz, bricked)) return bricked;
            }
            return sample_through_accessor(p);
        }
        [[gnu::noinline]] double sample_through_accessor(const Vec3& p) {
            if (!fast) return sampler.wsSample(openvdb::Vec3d(p[0], p[1], p[2]));
            const openvdb::Vec3d x((p[0] - translation[0]) * inverse_scale, (p[1] - translation[1]) * inverse_scale,
                                   (p[2] - translation[2]) * inverse_scale);
            const openvdb::Coord base(floor_index(x[0]), floor_index(x[1]), floor_index(x[2]));
            const openvdb::Vec3d uvw = x - base.asVec3d();
            if ((base.x() & 7) < 7 && (base.y() & 7) < 7 && (base.z() & 7) < 7) {
                // The stencil lies in one 8^3 block: a leaf, or a tile whose
                // one value is every voxel's.
                if (const Leaf* leaf = accessor.probeConstLeaf(base))
                    return detail::trilinear<8, 64>(leaf->buffer().data() + Leaf::coordToOffset(base), uvw[0], uvw[1],
                                                    uvw[2]);
                return detail::trilinear_constant(accessor.getValue(base), uvw[0], uvw[1], uvw[2]);
            }
            // Across blocks (usually two): find each block's leaf, or
            // its tile's value, once; then read each voxel from its block.
            const int sx = (base.x() & 7) == 7, sy = (base.y() & 7) == 7, sz = (base.z() & 7) == 7;
            const Leaf* block_leaf[2][2][2];
            double block_tile[2][2][2];
            double data[2][2][2];
            for (int i = 0; i <= sx; ++i)
                for (int j = 0; j <= sy; ++j)
                    for (int k = 0; k <= sz; ++k) {
                        const openvdb::Coord c = base.offsetBy(i, j, k);
                        block_leaf[i][j][k] = accessor.probeConstLeaf(c);
                        if (!block_leaf[i][j][k]) block_tile[i][j][k] = accessor.getValue(c);
                    }
            for (int i = 0; i < 2; ++i)
                for (int j = 0; j < 2; ++j)
                    for (int k = 0; k < 2; ++k) {
                        const int bi = i & sx, bj = j & sy, bk = k & sz;
                        const Leaf* leaf = block_leaf[bi][bj][bk];
                        data[i][j][k] = leaf ? leaf->getValue(base.offsetBy(i, j, k)) : block_tile[bi][bj][bk];
                    }
            return openvdb::tools::BoxSampler::trilinearInterpolation(data, uvw);
        }
        /// int(std::floor(x)), as BoxSampler computes it, without a libm call
        /// (baseline x86-64 has no rounding instruction).
        static openvdb::Int32 floor_index(double x) {
            if (!(std::fabs(x) < 0x1p30)) return static_cast<openvdb::Int32>(std::floor(x));
            const int t = static_cast<int>(x);  // toward zero
            return t - (x < static_cast<double>(t));
        }
        openvdb::DoubleGrid::ConstAccessor accessor;
        openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler;
        double inverse_scale = 1.0;
        openvdb::Vec3d translation{0.0, 0.0, 0.0};
        bool fast;                            ///< uniform_map: after the two it sets
        const BrickedGrid* bricks = nullptr;  ///< with `fast` only: bricks take index coordinates
    };
    struct VectorSampler {
        explicit VectorSampler(const openvdb::Vec3DGrid& g)
            : accessor(g.getConstAccessor()), sampler(accessor, g.transform()) {}
        openvdb::Vec3DGrid::ConstAccessor accessor;
        openvdb::tools::GridSampler<openvdb::Vec3DGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler;
    };
    struct Samplers {
        std::unique_ptr<ScalarSampler> scalar;
        std::unique_ptr<VectorSampler> vector;
    };
    /// Direct-mapped cache of samples keyed by position, across tetrahedra:
    /// a midpoint is created by every tetrahedron around its edge, and the
    /// grid is read once for all of them while it stays in the cache. Valid
    /// because a sample is a function of the position alone (the position's
    /// bits are compared in full, so there are no false hits). An empty entry
    /// holds no values (have = 0). 64 bytes an entry.
    class SampleCache {
    public:
        struct alignas(64) Entry {
            Vec3 position;
            std::uint32_t have;  ///< bit s: value[s..] holds the field of attribute slot s
            std::array<double, kMaxVertexAttributes> value;
            bool has(int slot) const { return have >> slot & 1u; }
        };
        static constexpr int kBits = 12;  ///< 256 KiB a criterion (a thread)

        SampleCache() : entries_(new Entry[std::size_t(1) << kBits]()) {}
        /// The entry for p, emptied and given to p unless it already holds p.
        Entry& find(const Vec3& p) {
            std::uint64_t bits[3];
            std::memcpy(bits, p.data(), sizeof bits);
            const std::uint64_t h = (bits[0] * 0x9e3779b97f4a7c15ULL) ^ (bits[1] * 0xc2b2ae3d27d4eb4fULL) ^
                                    (bits[2] * 0x165667b19e3779f9ULL);
            Entry& e = entries_[h >> (64 - kBits)];
            // Bit for bit: -0.0 and 0.0 are different points to a sampler
            // (the sign of a zero sample can follow them).
            if (std::memcmp(e.position.data(), bits, sizeof bits) != 0) {
                e.position = p;
                e.have = 0;
            }
            return e;
        }

    private:
        std::unique_ptr<Entry[]> entries_;
    };

    /// The rules for edge (a, b); midpoint(f) gives field f's value(s) at
    /// the midpoint, sampled on first use.
    template <class Midpoint>
    bool split_by_rules(const Vertex& a, const Vertex& b, Midpoint&& midpoint) {
        bool split = false;
        for (const FieldPlan::Rule& r : plan_->rules) {
            const int s = plan_->slot[r.field];
            switch (r.test) {
                case SplitTest::crossing:
                    split = (a.attributes[s] < r.value) != (b.attributes[s] < r.value);
                    break;
                case SplitTest::surface:
                    split = surface_splits(a, b, r.field, s, r.value, [&] { return midpoint(r.field)[0]; });
                    break;
                case SplitTest::error: {
                    const double interpolated = 0.5 * (a.attributes[s] + b.attributes[s]);
                    split = std::fabs(midpoint(r.field)[0] - interpolated) > r.value;
                    break;
                }
                case SplitTest::size: {
                    const double h = midpoint(r.field)[0];
                    split = h > 0.0 && squared_length(a, b) > h * h;
                    break;
                }
                case SplitTest::deform: {
                    const double* d = midpoint(r.field);
                    double e2 = 0.0;
                    for (int c = 0; c < 3; ++c) {
                        const double diff = d[c] - 0.5 * (a.attributes[s + c] + b.attributes[s + c]);
                        e2 += diff * diff;
                    }
                    split = e2 > r.value * r.value;
                    break;
                }
            }
            if (split) return true;
        }
        return false;
    }

    /// decide() for a plan of one surface rule: its test without the rule
    /// loop, with the sampler at hand. Every edge that splits is sampled
    /// (surface_splits), so its midpoint has its value.
    bool decide_surface(const Vertex& a, const Vertex& b, double& kept) {
        return surface_splits(a, b, single_field_, single_slot_, single_iso_, [&] {
            ++samples_;
            return kept = single_sampler_->sample(midpoint_position(a, b));
        });
    }

    /// The surface rule on field f (attribute s, iso value iso) for edge
    /// (a, b). phi_at_midpoint() gives the field at the midpoint; it is
    /// called for every edge that splits (a sign change included: its
    /// midpoint needs the value), and not where the ends are far enough from
    /// the iso-value to settle the test: with L the grid's gradient bound,
    ///     |phi(m) - iso| >= max over the ends of |phi - iso| - L |b - a| / 2,
    /// which is >= |b - a| / 2 there (the margins in surface_reach_ dwarf
    /// rounding), unless the clamp clause could fire.
    template <class PhiAtMidpoint>
    bool surface_splits(const Vertex& a, const Vertex& b, int f, int s, double iso,
                        PhiAtMidpoint&& phi_at_midpoint) const {
        const bool crossing = (a.attributes[s] < iso) != (b.attributes[s] < iso);
        const double length2 = squared_length(a, b);
        const double background = background_[f];
        const bool clamp_can_split = surface_clamp_can_split(background, length2);
        const double far = std::max(std::fabs(a.attributes[s] - iso), std::fabs(b.attributes[s] - iso));
        const bool settled = 4.0 * far * far >= surface_reach_[f] * length2;
        // One branch, on whether to sample: a sign change splits, and its
        // midpoint needs the sample anyway. The rest is combined as values
        // (each outcome is a coin toss to a branch predictor).
        if (!crossing & settled & !clamp_can_split) return false;
        return crossing | surface_midpoint_splits(phi_at_midpoint() - iso, iso, length2, f, [&] {
                   const Vec3 m = midpoint_position(a, b);
                   return BandExterior::Box{m[0], m[1], m[2], m[0], m[1], m[2]};
               });
    }

    /// At the clamp (|value| = background) the true distance is only known
    /// to be >= background, which may be within half an edge.
    static bool surface_clamp_can_split(double background, double length2) {
        return background > 0.0 && 4.0 * background * background < length2;
    }

    /// The surface rule's clause on the midpoint, phi = phi(m) - iso: the
    /// surface within half an edge of it. A value at the clamp of a band
    /// narrower than half the edge is no distance: there the band's exterior
    /// distance decides, for the region where() (the midpoint, or a box
    /// holding every midpoint asked about). surface_splits and
    /// splits_no_edge decide by this one test.
    template <class Where>
    bool surface_midpoint_splits(double phi, double iso, double length2, int f, Where&& where) const {
        const double background = background_[f];
        if (surface_clamp_can_split(background, length2) & (std::fabs(phi + iso) >= background)) [[unlikely]]
            return beyond_band_reaches(f, where(), 0.5 * std::sqrt(length2));
        return 4.0 * phi * phi < length2;
    }

    /// Whether the surface of field f comes within r of `where`, read from
    /// its band (BandExterior); without one, yes: the safe answer.
    [[gnu::noinline]] bool beyond_band_reaches(int f, const BandExterior::Box& where, double r) const {
        const BandExterior* exterior = exteriors_[std::size_t(f)].get();
        return exterior ? exterior->reaches(where, r) : true;
    }

    int components(int f) const { return samplers_[f].vector ? 3 : 1; }

    /// Samples field f at p into out[0] (scalar) or out[0..2] (vec3).
    void sample_field(int f, const Vec3& p, double* out) {
        ++samples_;
        if (samplers_[f].scalar) {
            out[0] = samplers_[f].scalar->sample(p);
            return;
        }
        const openvdb::Vec3d d = samplers_[f].vector->sampler.wsSample(openvdb::Vec3d(p[0], p[1], p[2]));
        for (int c = 0; c < 3; ++c)
            out[c] = d[c];
    }
    /// Field f at the entry's point (value[0], or value[0..2] for a vec3),
    /// sampled on first use.
    const double* sampled_value(SampleCache::Entry& e, int f) {
        const int s = plan_->slot[f];
        if (!e.has(s)) {
            sample_field(f, e.position, e.value.data() + s);
            e.have |= 1u << s;
        }
        return e.value.data() + s;
    }

    void make_samplers();

    const GridSet* grids_;
    const FieldPlan* plan_;
    std::vector<std::shared_ptr<const BrickedGrid>> bricks_;  ///< per field; shared by copies
    /// Per field: the band's exterior of a level set a surface rule reads; shared by copies.
    std::vector<std::shared_ptr<const BandExterior>> exteriors_;
    std::shared_ptr<const EdgeMarks> marks_;  ///< shared by copies
    std::vector<Samplers> samplers_;
    std::vector<double> background_;
    /// Per field: (1 + L)^2 with margins, L the gradient bound in world
    /// units (BrickedGrid); infinity where none is known.
    std::vector<double> surface_reach_;
    int single_field_ = -1;            ///< the one field sampled, if the plan samples one scalar; else -1
    int single_slot_ = 0;              ///< its attribute
    bool single_surface_ = false;      ///< the plan is one surface rule on it
    bool settles_tetrahedra_ = false;  ///< single_surface_, sampled from bricks (splits_no_edge)
    double single_iso_ = 0.0;          ///< that rule's iso value
    ScalarSampler* single_sampler_ = nullptr;
    SampleCache cache_;
    std::uint64_t samples_ = 0;
};

static_assert(SamplingCriterion<FieldCriterion> && EdgeValueCriterion<FieldCriterion> &&
              TetrahedronSettlingCriterion<FieldCriterion>);

}  // namespace tetstream
