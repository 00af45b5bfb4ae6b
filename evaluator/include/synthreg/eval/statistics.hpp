#pragma once
// Summary statistics with the conventions of numpy and scipy (docs/evaluation.md
// "Statistics"): quantiles by linear interpolation (numpy default), std with ddof = 0,
// Spearman's ρ with average ranks for ties and scipy's two-sided t-distribution p-value.
#include <vector>

namespace synthreg::eval {

/// numpy.quantile(values, q) with the default 'linear' method; NaN for an empty input.
/// Non-finite values must have been removed by the caller.
[[nodiscard]] double quantile(std::vector<double> values, double q);
[[nodiscard]] double mean(const std::vector<double>& values);
/// Population standard deviation (ddof = 0), two-pass.
[[nodiscard]] double std_dev(const std::vector<double>& values);

/// Ranks 1..n, ties get the average of their ranks (scipy.stats.rankdata 'average').
[[nodiscard]] std::vector<double> average_ranks(const std::vector<double>& values);

struct Spearman {
  double rho = 0.0;      ///< NaN when either input is constant or n < 2
  double p_value = 0.0;  ///< two-sided, Student t with n − 2 dof; NaN when rho is NaN or n < 3
  std::size_t n = 0;
};
/// Spearman's ρ of paired samples (pairs with a non-finite member are dropped first).
[[nodiscard]] Spearman spearman(const std::vector<double>& a, const std::vector<double>& b);

/// The regularised incomplete beta function I_x(a, b) (continued fraction, Lentz's method;
/// Numerical Recipes 3rd ed. §6.4), accurate to ~1e-15.
[[nodiscard]] double incomplete_beta(double a, double b, double x);
/// Two-sided p-value of Student's t statistic with `dof` degrees of freedom: 2·sf(|t|) = I_{dof/(dof+t²)}(dof/2, 1/2).
[[nodiscard]] double student_t_two_sided_p(double t, double dof);

}  // namespace synthreg::eval
