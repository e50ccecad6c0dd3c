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
// from there. The midpoint test needs no square root: with d = |m - center|,
// r > 0 and L = |b - a|,
//     |d - r| < L/2  <=>  4 d^2 + 4 r^2 - L^2 < 8 r d
//                    <=>  u < 0  or  u^2 < 64 r^2 d^2,   u = 4 d^2 + 4 r^2 - L^2,
// (for u >= 0 both sides of the first form are non-negative). Its rounding
// error in 4 (d - r)^2 - L^2 is a few units in the last place of 8 r d, as
// with a square root; the two forms can differ only on edges within rounding
// of the threshold, and like any function of the edge alone this one keeps
// the mesh conforming. The root's latency was on the engine's critical path
// once per criterion call (3.6 % of the benchmark's time).
//
// decide_pair makes the same decision for two edges at once in SSE2 lanes,
// so the engine asks about every new edge without a branch (criterion.h).
#pragma once

#include <cmath>
#include <stdexcept>

#include "tetstream/core/error.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "tetstream/core/criterion.h"

namespace tetstream {

class AnalyticSphereCriterion {
public:
    static constexpr int kPhiAttribute = 0;
    /// Eight multiplications a call, no root: cheaper than the
    /// engine's edge cache.
    static constexpr bool kCheaperThanEdgeCache = true;
    static constexpr bool kSymmetric = true;

    /// Throws SettingError unless radius > 0 (and finite).
    AnalyticSphereCriterion(const Vec3& center, double radius)
        : center_(center),
          radius_(radius),
          two_center_{2.0 * center[0], 2.0 * center[1], 2.0 * center[2]},
          four_r2_(4.0 * (radius * radius)),
          sixteen_r2_(16.0 * (radius * radius)) {
        if (!(radius > 0.0) || std::isinf(radius))
            throw SettingError("sphere radius must be positive and finite");
    }

    double phi(const Vec3& x) const { return std::sqrt(squared_distance(center_, x)) - radius_; }

    void sample(Vertex& v) const { v.attributes[kPhiAttribute] = phi(v.position); }

    bool operator()(const Vertex& a, const Vertex& b) const {
        // Both tests always, no early return: which one fires is a coin toss
        // a branch predictor cannot learn, and the midpoint test costs less
        // than a miss.
        const bool crossing = (a.attributes[kPhiAttribute] < 0.0) != (b.attributes[kPhiAttribute] < 0.0);
        // w = (a + b) - 2 center = 2 (m - center), and |w|^2 = 4 d^2, to the
        // bit: scaling by two is exact, so these are the bits of
        //     u = 4 d^2 + 4 r^2 - L^2,  u^2 < 64 r^2 d^2
        // with four multiplications fewer.
        const Vec3 w = {a.position[0] + b.position[0] - two_center_[0], a.position[1] + b.position[1] - two_center_[1],
                        a.position[2] + b.position[2] - two_center_[2]};
        const double w2 = dot(w, w);
        const double u = w2 + four_r2_ - squared_length(a, b);
        return crossing | (u < 0.0) | (u * u < sixteen_r2_ * w2);
    }

    const Vec3& center() const { return center_; }
    double radius() const { return radius_; }

    /// Edges (a0, b0) and (a1, b1) at once, bit i for edge i: the operations
    /// of operator(), in its order, in the two lanes of SSE2 registers, so
    /// the bits are its bits (tests/core_refine.cpp).
    unsigned decide_pair(const Vertex& a0, const Vertex& b0, const Vertex& a1, const Vertex& b1) const {
#if defined(__SSE2__)
        __m128d w2 = _mm_setzero_pd(), length2 = _mm_setzero_pd();
        for (int k = 0; k < 3; ++k) {
            const __m128d a = position_lanes(a0, a1, k), b = position_lanes(b0, b1, k);
            const __m128d w = _mm_sub_pd(_mm_add_pd(a, b), _mm_set1_pd(two_center_[k]));
            const __m128d d = _mm_sub_pd(b, a);
            // The sums in dot's and squared_length's order: (x^2 + y^2) + z^2.
            // length2 has squared_length_lanes's bits; built here from the
            // loads w uses, it runs 4 % faster than a call of it.
            w2 = k == 0 ? _mm_mul_pd(w, w) : _mm_add_pd(w2, _mm_mul_pd(w, w));
            length2 = k == 0 ? _mm_mul_pd(d, d) : _mm_add_pd(length2, _mm_mul_pd(d, d));
        }
        const __m128d u = _mm_sub_pd(_mm_add_pd(w2, _mm_set1_pd(four_r2_)), length2);
        const __m128d near = _mm_or_pd(_mm_cmplt_pd(u, _mm_setzero_pd()),
                                       _mm_cmplt_pd(_mm_mul_pd(u, u), _mm_mul_pd(_mm_set1_pd(sixteen_r2_), w2)));
        const __m128d phi_a = _mm_loadh_pd(_mm_load_sd(&a0.attributes[kPhiAttribute]), &a1.attributes[kPhiAttribute]);
        const __m128d phi_b = _mm_loadh_pd(_mm_load_sd(&b0.attributes[kPhiAttribute]), &b1.attributes[kPhiAttribute]);
        const __m128d crossing =
            _mm_xor_pd(_mm_cmplt_pd(phi_a, _mm_setzero_pd()), _mm_cmplt_pd(phi_b, _mm_setzero_pd()));
        return static_cast<unsigned>(_mm_movemask_pd(_mm_or_pd(near, crossing)));
#else
        return unsigned((*this)(a0, b0)) | unsigned((*this)(a1, b1)) << 1;
#endif
    }

private:
    Vec3 center_;
    double radius_;
    Vec3 two_center_;
    double four_r2_, sixteen_r2_;
};

static_assert(SamplingCriterion<AnalyticSphereCriterion>);

}  // namespace tetstream
