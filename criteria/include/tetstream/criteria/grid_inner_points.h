// tetstream — Fig. 4's face and volume tests read from grids
// (core/inner_points.h): a level `iso` of a scalar grid passes through a
// face or a tetrahedron whose corners all lie on one side of it, so that
// none of its edges can see it ("a tetrahedron may contain a zero contour
// of the defining function which does not intersect its edges", Ruprecht &
// Müller 1998, §4).
//
// The grid is sampled (trilinear, world space, as the edge criteria sample
// it) on a lattice of barycentric points strictly inside the face or the
// tetrahedron (for_each_inner_lattice_point), `spacing` apart at most along
// its longest edge: the grid's voxel, since no finer feature is in the
// grid. The corners come in key order, so a face's answer and its point
// are the face's alone, the same in both tetrahedra that share it. The
// point is a lattice point past the level, the farthest from the simplex's
// faces (the least thin pieces), the deepest of those: its edges to the
// corners then cross the level, and the edge rules see the feature from
// there on. Several levels (GridLevel) are tried in the order given; the
// first that fires places the point.
//
// Limits: a face fires only while its least altitude exceeds `least_size`,
// a tetrahedron while its least height does (a face point leaves the
// longest edge as it was); neither fires when thinner than kLeastShape of
// its longest edge, whose pieces would be thinner still. A lattice is at
// most kMaxLatticeSteps steps along an edge: a face or tetrahedron larger
// than that many voxels is sampled more coarsely.
//
// Thread safety: one object per thread (it owns an OpenVDB accessor); the
// grid is shared and must not change.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <utility>
#include <vector>

#include "tetstream/core/geometry.h"
#include "tetstream/core/inner_points.h"

namespace tetstream {

/// The least and greatest value in each leaf node of a grid (every voxel,
/// active or not): a trilinear sample is a mean of eight voxels, so a
/// region whose nodes' values all lie on one side of a level has no sample
/// past it, and its lattice need not be read. Built once for a grid, then
/// read-only (any threads).
class LeafValueBounds {
public:
    explicit LeafValueBounds(const openvdb::DoubleGrid& grid);

    /// Whether a sample inside the world box [lo, hi] may lie at or above
    /// `iso` (above == true) or below it. `accessor` is the caller's own.
    bool may_reach(const Vec3& lo, const Vec3& hi, double iso, bool above,
                   const openvdb::DoubleGrid::ConstAccessor& accessor) const;

private:
    static std::uint64_t node_key(const openvdb::Coord& origin);
    const openvdb::DoubleGrid* grid_;
    std::unordered_map<std::uint64_t, std::pair<double, double>> nodes_;
};

/// One level that Fig. 4's points look for: `iso` of `grid`, sampled a
/// `spacing` apart (its voxel), with the grid's leaf bounds (null: every
/// lattice is read).
struct GridLevel {
    const openvdb::DoubleGrid* grid = nullptr;
    double iso = 0.0;
    double spacing = 0.0;
    std::shared_ptr<const LeafValueBounds> bounds;
};

class GridInnerPoints final : public InnerPointTest {
public:
    static constexpr int kMaxLatticeSteps = 64;
    static constexpr double kLeastShape = 0.1;

    /// The grids must outlive the object; `least_size` > 0.
    GridInnerPoints(const std::vector<GridLevel>& levels, double least_size) : least_size_(least_size) {
        for (const GridLevel& level : levels)
            samplers_.push_back(std::make_unique<LevelSampler>(level));
    }

    bool face_point(const Vertex& a, const Vertex& b, const Vertex& c, Vec3& at) override {
        const double longest =
            std::sqrt(std::max({squared_distance(a.position, b.position), squared_distance(b.position, c.position),
                                squared_distance(c.position, a.position)}));
        const double altitude = 2.0 * triangle_area(a.position, b.position, c.position) / longest;
        if (!(altitude > least_size_) || !(altitude > kLeastShape * longest)) return false;
        return any_level_past<3>({&a, &b, &c}, longest, at);
    }

    bool inner_point(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d, Vec3& at) override {
        const Vec3 &p = a.position, &q = b.position, &r = c.position, &s = d.position;
        const double largest_face = 2.0 * std::max({triangle_area(q, r, s), triangle_area(p, r, s),
                                                    triangle_area(p, q, s), triangle_area(p, q, r)});
        const double height = std::fabs(orient3d(p, q, r, s)) / largest_face;
        double longest2 = 0;
        const Vec3* v[4] = {&p, &q, &r, &s};
        for (int i = 0; i < 4; ++i)
            for (int j = i + 1; j < 4; ++j)
                longest2 = std::max(longest2, squared_distance(*v[i], *v[j]));
        const double longest = std::sqrt(longest2);
        if (!(height > least_size_) || !(height > kLeastShape * longest)) return false;
        return any_level_past<4>({&a, &b, &c, &d}, longest, at);
    }

    std::uint64_t samples() const override { return samples_; }

private:
    /// A level's grid, behind this object's own accessor.
    struct LevelSampler {
        explicit LevelSampler(const GridLevel& l)
            : accessor(l.grid->getConstAccessor()), sampler(accessor, l.grid->transform()), level(l) {}
        openvdb::DoubleGrid::ConstAccessor accessor;
        openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler;
        GridLevel level;
    };

    template <std::size_t N>
    bool any_level_past(const std::array<const Vertex*, N>& v, double longest, Vec3& at) {
        for (const auto& s : samplers_)
            if (central_past_level<N>(*s, v, longest, at)) return true;
        return false;
    }

    double value_at(LevelSampler& s, const Vec3& x) {
        ++samples_;
        return s.sampler.wsSample(openvdb::Vec3d(x[0], x[1], x[2]));
    }

    /// With the corners `v` (key order) all on one side of the level: the
    /// inner lattice point past it that lies farthest from the simplex's
    /// faces, the deepest past the level of those, if one is past it.
    template <std::size_t N>
    bool central_past_level(LevelSampler& s, const std::array<const Vertex*, N>& v, double longest, Vec3& at) {
        const double iso = s.level.iso;
        const bool below = value_at(s, v[0]->position) < iso;
        // The bounds first: where no sample in the box can lie past the
        // level, the answer is no whatever the other corners read.
        Vec3 lo = v[0]->position, hi = v[0]->position;
        for (std::size_t i = 1; i < N; ++i)
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::min(lo[k], v[i]->position[k]);
                hi[k] = std::max(hi[k], v[i]->position[k]);
            }
        if (s.level.bounds && !s.level.bounds->may_reach(lo, hi, iso, below, s.accessor)) return false;
        for (std::size_t i = 1; i < N; ++i)
            if ((value_at(s, v[i]->position) < iso) != below) return false;  // an edge sees it
        const int n = std::clamp(int(std::ceil(longest / s.level.spacing)), int(N), kMaxLatticeSteps);
        int best_weight = 0;  // none yet
        double best_depth = 0.0;
        for_each_inner_lattice_point<N>(v, n, [&](const Vec3& x, int weight) {
            if (weight < best_weight) return;
            const double value = value_at(s, x);
            if ((value < iso) == below) return;
            const double depth = below ? value - iso : iso - value;  // past the level
            if (weight > best_weight || depth > best_depth) {
                best_weight = weight;
                best_depth = depth;
                at = x;
            }
        });
        return best_weight > 0;
    }

    std::vector<std::unique_ptr<LevelSampler>> samplers_;
    double least_size_;
    std::uint64_t samples_ = 0;
};

}  // namespace tetstream
