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
// endpoint values and samples only the midpoint. A midpoint sampled for a
// decision is remembered, so the vertex the engine then creates there is not
// sampled again.
//
// Narrow-band level sets know distances only inside their band; outside they
// return +-background. For `surface`, the refine job widens the band of the
// grid it reads (GridSet::widen_band) until it covers half the longest input
// edge — no edge of the refinement is longer — so the test never reads a
// clamped value where its outcome depends on it; a value at the clamp with
// the band still too narrow for the edge splits (the safe answer).
//
// Thread safety: one FieldCriterion per thread (it owns OpenVDB accessors,
// which are not thread-safe, and the midpoint memo); the grids are shared.
#pragma once

#include <openvdb/tools/Interpolation.h>

#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "tetstream/core/criterion.h"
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

class FieldCriterion {
public:
    FieldCriterion(const GridSet& grids, const FieldPlan& plan);
    FieldCriterion(const FieldCriterion& other) : FieldCriterion(*other.grids_, *other.plan_) {}
    FieldCriterion& operator=(const FieldCriterion&) = delete;

    /// Samples every planned field at v into its attribute slots.
    void sample(Vertex& v) {
        const Memo* memo = find_memo(v.position);
        for (int f : plan_->sampled) {
            const int slot = plan_->slot[f];
            if (memo && memo->have[slot]) {
                for (int c = 0; c < components(f); ++c)
                    v.attributes[slot + c] = memo->value[slot][c];
                continue;
            }
            sample_field(f, v.position, v.attributes.data() + slot);
        }
    }

    /// The OR of the rules for edge (a, b), a before b in canonical order.
    bool operator()(const Vertex& a, const Vertex& b) {
        Memo& m = next_memo(midpoint_position(a, b));
        bool split = false;
        for (const FieldPlan::Rule& r : plan_->rules) {
            const int s = plan_->slot[r.field];
            switch (r.test) {
                case SplitTest::crossing:
                    split = (a.attributes[s] < r.value) != (b.attributes[s] < r.value);
                    break;
                case SplitTest::surface: {
                    if ((a.attributes[s] < r.value) != (b.attributes[s] < r.value)) {
                        split = true;
                        break;
                    }
                    const double phi = scalar_at(m, r.field) - r.value;
                    const double length2 = squared_length(a, b);
                    const double background = background_[r.field];
                    // At the clamp the true distance is only known to be >= background.
                    split = 4.0 * phi * phi < length2 || (background > 0.0 && std::fabs(phi + r.value) >= background &&
                                                          4.0 * background * background < length2);
                    break;
                }
                case SplitTest::error: {
                    const double interpolated = 0.5 * (a.attributes[s] + b.attributes[s]);
                    split = std::fabs(scalar_at(m, r.field) - interpolated) > r.value;
                    break;
                }
                case SplitTest::size: {
                    const double h = scalar_at(m, r.field);
                    split = h > 0.0 && squared_length(a, b) > h * h;
                    break;
                }
                case SplitTest::deform: {
                    const std::array<double, 3>& d = vector_at(m, r.field);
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

    /// Grid samples taken by this object (for benchmarks).
    std::uint64_t samples() const { return samples_; }

private:
    static constexpr int kMemo = 32;  ///< more than the new edges of any split (25)
    static constexpr int kMaxFields = kMaxVertexAttributes;

    /// Trilinear sampling as BoxSampler does it, with a fast path for the
    /// common case: a uniform scale (+ translation) transform and all eight
    /// voxels in one leaf node, read straight from its buffer. Both paths
    /// interpolate the same eight values the same way
    /// (BoxSampler::trilinearInterpolation), so which one runs never changes
    /// a result, and the path is itself a function of the point.
    struct ScalarSampler {
        using Leaf = openvdb::DoubleTree::LeafNodeType;
        explicit ScalarSampler(const openvdb::DoubleGrid& g)
            : accessor(g.getConstAccessor()), sampler(accessor, g.transform()) {
            const openvdb::math::Transform& xf = g.transform();
            if (auto m = xf.constMap<openvdb::math::UniformScaleMap>()) {
                fast = true;
                inverse_scale = m->getInvScale()[0];
            } else if (auto mt = xf.constMap<openvdb::math::UniformScaleTranslateMap>()) {
                fast = true;
                inverse_scale = mt->getInvScale()[0];
                translation = mt->getTranslation();
            }
        }
        double sample(const Vec3& p) {
            if (!fast) return sampler.wsSample(openvdb::Vec3d(p[0], p[1], p[2]));
            const openvdb::Vec3d x((p[0] - translation[0]) * inverse_scale, (p[1] - translation[1]) * inverse_scale,
                                   (p[2] - translation[2]) * inverse_scale);
            const openvdb::Coord base(static_cast<openvdb::Int32>(std::floor(x[0])),
                                      static_cast<openvdb::Int32>(std::floor(x[1])),
                                      static_cast<openvdb::Int32>(std::floor(x[2])));
            const openvdb::Vec3d uvw = x - base.asVec3d();
            double data[2][2][2];
            const Leaf* leaf = accessor.probeConstLeaf(base);
            if (leaf && (base.x() & 7) < 7 && (base.y() & 7) < 7 && (base.z() & 7) < 7) {
                const double* v = leaf->buffer().data() + Leaf::coordToOffset(base);
                data[0][0][0] = v[0];
                data[0][0][1] = v[1];
                data[0][1][0] = v[8];
                data[0][1][1] = v[9];
                data[1][0][0] = v[64];
                data[1][0][1] = v[65];
                data[1][1][0] = v[72];
                data[1][1][1] = v[73];
            } else {
                openvdb::tools::BoxSampler::getValues(data, accessor, base);
            }
            return openvdb::tools::BoxSampler::trilinearInterpolation(data, uvw);
        }
        openvdb::DoubleGrid::ConstAccessor accessor;
        openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler;
        bool fast = false;
        double inverse_scale = 1.0;
        openvdb::Vec3d translation{0.0, 0.0, 0.0};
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
    /// Samples taken at one midpoint while deciding its edge, by attribute slot.
    struct Memo {
        Vec3 position{};
        std::array<bool, kMaxFields> have{};
        std::array<std::array<double, 3>, kMaxFields> value{};
    };

    int components(int f) const { return samplers_[f].vector ? 3 : 1; }

    Memo& next_memo(const Vec3& p) {
        Memo& m = memo_[memo_next_++ % kMemo];
        m.position = p;
        m.have = {};
        return m;
    }
    /// The memo of a midpoint decided recently, newest first; nullptr if none.
    const Memo* find_memo(const Vec3& p) const {
        for (int i = 1; i <= kMemo && i <= static_cast<int>(memo_next_); ++i) {
            const Memo& m = memo_[(memo_next_ - i) % kMemo];
            if (m.position == p) return &m;
        }
        return nullptr;
    }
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
    /// Field f at the memo's midpoint, sampled on first use.
    const std::array<double, 3>& memo_value(Memo& m, int f) {
        const int s = plan_->slot[f];
        if (!m.have[s]) {
            sample_field(f, m.position, m.value[s].data());
            m.have[s] = true;
        }
        return m.value[s];
    }
    double scalar_at(Memo& m, int f) { return memo_value(m, f)[0]; }
    const std::array<double, 3>& vector_at(Memo& m, int f) { return memo_value(m, f); }

    const GridSet* grids_;
    const FieldPlan* plan_;
    std::vector<Samplers> samplers_;
    std::vector<double> background_;
    std::array<Memo, kMemo> memo_{};
    std::uint64_t memo_next_ = 0;
    std::uint64_t samples_ = 0;
};

static_assert(SamplingCriterion<FieldCriterion>);

}  // namespace tetstream
