// tetstream — tetrahedron shape measures.
#include "tetstream/core/geometry.h"

#include <limits>

namespace tetstream {

double radius_ratio(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    const double six_volume = std::fabs(orient3d(a, b, c, d));
    if (six_volume == 0.0) return 0.0;
    const double area =
        triangle_area(b, c, d) + triangle_area(a, c, d) + triangle_area(a, b, d) + triangle_area(a, b, c);
    const double r_in = 0.5 * six_volume / area;  // 3V / A
    // Circumradius from the products of opposite edge lengths p, q, r:
    // R = sqrt((p+q+r)(p+q-r)(p-q+r)(-p+q+r)) / (24 V).
    const double p = norm(sub(b, a)) * norm(sub(d, c));
    const double q = norm(sub(c, a)) * norm(sub(d, b));
    const double r = norm(sub(d, a)) * norm(sub(c, b));
    double prod = (p + q + r) * (p + q - r) * (p - q + r) * (-p + q + r);
    if (prod < 0.0) prod = 0.0;
    const double r_circ = std::sqrt(prod) / (4.0 * six_volume);
    return 3.0 * r_in / r_circ;
}

double relative_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    // Scaled by powers of two (exact): first the points by their largest
    // coordinate, so no difference overflows, then the differences by
    // their largest, so neither the determinant nor the lengths overflow or
    // underflow whatever the mesh's units; the ratio does not depend on it.
    double extent = 0.0;
    for (const Vec3* p : {&a, &b, &c, &d})
        for (double e : *p)
            extent = std::fmax(extent, std::fabs(e));
    if (!std::isfinite(extent)) return std::numeric_limits<double>::quiet_NaN();
    int exponent = 0;
    std::frexp(extent, &exponent);
    auto scaled = [&](const Vec3& p) { return Vec3{std::ldexp(p[0], -exponent), std::ldexp(p[1], -exponent),
                                                   std::ldexp(p[2], -exponent)}; };
    const Vec3 a1 = scaled(a);
    Vec3 u = sub(scaled(b), a1), v = sub(scaled(c), a1), w = sub(scaled(d), a1);
    double largest = 0.0;
    for (const Vec3* x : {&u, &v, &w})
        for (double e : *x)
            largest = std::fmax(largest, std::fabs(e));
    if (!(largest > 0.0)) return std::numeric_limits<double>::quiet_NaN();
    std::frexp(largest, &exponent);
    for (Vec3* x : {&u, &v, &w})
        for (double& e : *x)
            e = std::ldexp(e, -exponent);
    return dot(w, cross(u, v)) / (norm(u) * norm(v) * norm(w));
}

}  // namespace tetstream
