// tetstream — the built-in analytic sphere criterion.
//
// phi(x) = |x - center| - radius, a signed distance (Lipschitz 1). An edge
// (a, b) is split iff phi changes sign between its endpoints or
// |phi(m)| < |b - a| / 2 at its midpoint m: the second test catches a surface
// that enters and leaves the edge between two endpoints of the same sign,
// which a sign test alone misses. With RefineLimits::min_length = h this is
// the workload of the core benchmark (bench/engine_throughput.cpp) and the
// default criterion of the command-line program; without a length limit it
// refines without end (up to the level limit), as any surface criterion does.
//
// phi is sampled once per vertex (attribute 0) and the decision reads it
// from there; only phi(m) is computed per edge. Comparisons are made on
// squares, so the only square roots are the distances themselves.
#pragma once

#include <cmath>

#include "tetstream/core/criterion.h"

namespace tetstream {

class AnalyticSphereCriterion {
public:
    static constexpr int kPhiAttribute = 0;

    AnalyticSphereCriterion(const Vec3& center, double radius) : center_(center), radius_(radius) {}

    double phi(const Vec3& x) const { return std::sqrt(squared_distance(center_, x)) - radius_; }

    void sample(Vertex& v) const { v.attributes[kPhiAttribute] = phi(v.position); }

    bool operator()(const Vertex& a, const Vertex& b) const {
        // Both tests always, no early return: which one fires is a coin toss
        // a branch predictor cannot learn, and phi(m) costs less than a miss.
        const bool crossing = (a.attributes[kPhiAttribute] < 0.0) != (b.attributes[kPhiAttribute] < 0.0);
        const double phi_m = phi(midpoint_position(a, b));
        return crossing | (4.0 * phi_m * phi_m < squared_length(a, b));
    }

    const Vec3& center() const { return center_; }
    double radius() const { return radius_; }

private:
    Vec3 center_;
    double radius_;
};

static_assert(SamplingCriterion<AnalyticSphereCriterion>);

}  // namespace tetstream
