// tetstream — the built-in analytic sphere criterion.
//
// phi(x) = |x - center| - radius, a signed distance (Lipschitz 1). An edge
// (a, b) is split iff it is longer than h and either phi changes sign between
// its endpoints or |phi(m)| < |b - a| / 2 at its midpoint m: the second test
// catches a surface that enters and leaves the edge between two endpoints of
// the same sign, which a sign test alone misses. This is the workload of the
// core benchmark (bench/engine_throughput.cpp) and the default criterion of
// the command-line program.
//
// phi is sampled once per vertex (attribute 0) and the decision reads it
// from there; only phi(m) is computed per edge. Comparisons are made on squares, so the only square roots are the
// distances themselves.
#pragma once

#include <cmath>

#include "tetstream/core/criterion.h"

namespace tetstream {

class AnalyticSphereCriterion {
public:
    static constexpr int kPhiAttribute = 0;

    AnalyticSphereCriterion(const Vec3& center, double radius, double min_length)
        : center_(center), radius_(radius), min_length2_(min_length * min_length) {}

    double phi(const Vec3& x) const { return std::sqrt(squared_distance(center_, x)) - radius_; }

    void sample(Vertex& v) const { v.attributes[kPhiAttribute] = phi(v.position); }

    bool operator()(const Vertex& a, const Vertex& b) const {
        // Cheapest test first: most edges deep in the refinement are short.
        const double length2 = squared_length(a, b);
        if (!(length2 > min_length2_)) return false;
        if ((a.attributes[kPhiAttribute] < 0.0) != (b.attributes[kPhiAttribute] < 0.0)) return true;
        const double phi_m = phi(midpoint_position(a, b));
        return 4.0 * phi_m * phi_m < length2;
    }

    const Vec3& center() const { return center_; }
    double radius() const { return radius_; }

private:
    Vec3 center_;
    double radius_;
    double min_length2_;
};

static_assert(SamplingCriterion<AnalyticSphereCriterion>);

}  // namespace tetstream
