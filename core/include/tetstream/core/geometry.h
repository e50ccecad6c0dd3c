// tetstream — small fixed-size geometry: vectors, orientation, volume, shape.
//
// Everything here is a pure function of its arguments. Functions that feed a
// split decision (squared_length) take endpoints in canonical order; see
// edge_order.h.
#pragma once

#include <array>
#include <cmath>

namespace tetstream {

using Vec3 = std::array<double, 3>;

constexpr Vec3 sub(const Vec3& a, const Vec3& b) {
    return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
constexpr Vec3 add(const Vec3& a, const Vec3& b) {
    return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
constexpr Vec3 scale(const Vec3& a, double s) {
    return {a[0] * s, a[1] * s, a[2] * s};
}
constexpr double dot(const Vec3& a, const Vec3& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const Vec3& a) {
    return std::sqrt(dot(a, a));
}
constexpr double squared_distance(const Vec3& a, const Vec3& b) {
    const Vec3 d = sub(b, a);
    return dot(d, d);
}

/// Six times the signed volume of (a, b, c, d); positive when d lies on the
/// side of triangle (a, b, c) its normal (b-a)x(c-a) points away from, i.e.
/// det[b-a, c-a, d-a] > 0. tetstream's tetrahedra are positive in this sense.
constexpr double orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    return dot(sub(d, a), cross(sub(b, a), sub(c, a)));
}

constexpr double signed_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    return orient3d(a, b, c, d) / 6.0;
}

/// Area of triangle (a, b, c).
inline double triangle_area(const Vec3& a, const Vec3& b, const Vec3& c) {
    return 0.5 * norm(cross(sub(b, a), sub(c, a)));
}

/// Radius ratio 3 r_in / r_circ: 1 for the regular tetrahedron, 0 when flat.
double radius_ratio(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// The smallest relative volume (see relative_volume) of a sound
/// tetrahedron. Rounding moves orient3d by a few units of 1e-16 times the
/// product of the edge lengths from a, so above this floor its sign is the
/// sign of the exact determinant with a margin of ten thousand roundings;
/// below it a tetrahedron is degenerate for any practical purpose (its
/// corners all but coplanar, the solvers that read it divide by its volume).
inline constexpr double kDegenerateRelativeVolume = 1e-12;

/// The range of coordinates tetstream computes in: within it a volume (a
/// length cubed) and an area (the root of a length to the fourth, as
/// triangle_area computes it) stay finite doubles, so no sum or test meets
/// an overflow; beyond it a mesh is refused (rescale it).
inline constexpr double kLargestCoordinate = 1e75;
inline bool is_coordinate_in_range(double c) {
    return std::fabs(c) <= kLargestCoordinate;  // false for NaN and infinities
}

/// The least six-volume (|orient3d|) of an input tetrahedron: about the
/// cube of an edge of 1e-67, so that its leaves down to the level ceiling
/// (edges halved 30 times) keep their areas' squares (an edge to the
/// fourth, as triangle_area computes them) above the doubles' underflow at
/// 2e-308, and their volumes with them.
inline constexpr double kSmallestInputSixVolume = 1e-200;

/// orient3d(a, b, c, d) / (|b - a| |c - a| |d - a|): 1/sqrt(2) for the
/// regular tetrahedron, 1 for a cube corner, 0 when flat, negative when
/// inverted; independent of scale. NaN for coincident corners.
double relative_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// True iff (a, b, c, d) is positively oriented with relative volume above
/// kDegenerateRelativeVolume. Square-root-free on the common path (squared
/// lengths within about 1e+-50 of 1); exact in sign otherwise through
/// relative_volume.
inline bool is_sound_tetrahedron(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    const Vec3 u = sub(b, a), v = sub(c, a), w = sub(d, a);
    const double det = dot(w, cross(u, v));
    const double lengths = dot(u, u) * dot(v, v) * dot(w, w);
    const double det2 = det * det;
    if (lengths > 1e-300 && lengths < 1e300 && det2 > 1e-300) [[likely]]
        return det > 0.0 && det2 > kDegenerateRelativeVolume * kDegenerateRelativeVolume * lengths;
    return relative_volume(a, b, c, d) > kDegenerateRelativeVolume;
}

}  // namespace tetstream
