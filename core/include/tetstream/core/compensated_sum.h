// tetstream — compensated summation (Neumaier's variant of Kahan's).
//
// Volume checks add millions of small terms; a plain double sum loses digits
// in proportion to the count, a compensated one keeps the error at a few ulp
// of the result.
#pragma once

#include <cmath>

namespace tetstream {

class CompensatedSum {
public:
    void add(double v) {
        const double t = sum_ + v;
        compensation_ += std::fabs(sum_) >= std::fabs(v) ? (sum_ - t) + v : (v - t) + sum_;
        sum_ = t;
    }
    /// Adds another sum's terms (a chunk's, a thread's), keeping its compensation.
    void add(const CompensatedSum& other) {
        add(other.sum_);
        compensation_ += other.compensation_;
    }
    double value() const { return sum_ + compensation_; }

private:
    double sum_ = 0.0;
    double compensation_ = 0.0;
};

}  // namespace tetstream
