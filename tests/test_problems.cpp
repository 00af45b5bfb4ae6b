// Registration problems: each protocol's misplacements have the documented distribution.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "synthreg/error.hpp"
#include "synthreg/generator/problems.hpp"
#include "test_support.hpp"

using namespace synthreg;

namespace {

constexpr std::size_t kViews = 4;

// Pairs (s, t) with overlap 0.1 * (s + t) + 0.05: overlap thresholds select known pairs.
std::vector<double> overlaps() {
  std::vector<double> o(kViews * kViews, 1.0);
  for (std::size_t s = 0; s < kViews; ++s)
    for (std::size_t t = 0; t < kViews; ++t) o[s * kViews + t] = 0.1 * double(s + t) + 0.05;
  return o;
}

std::vector<Vec3d> centroids() {
  std::vector<Vec3d> c(kViews * kViews);
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = Vec3d(0.1 * double(i), -1.0, 2.0 + 0.01 * double(i));
  return c;
}

double deg(const Mat4d& T) { return rotation_angle(T.topLeftCorner<3, 3>()) * 180.0 / M_PI; }

}  // namespace

TEST(Problems, OverlapRangeSelectsPairs) {
  ProblemSpec spec;
  spec.min_overlap = 0.3;  // s + t >= 3 (0.35 and up)
  const auto problems = make_problems(spec, kViews, overlaps(), centroids(), 1);
  std::size_t expected = 0;
  for (std::size_t s = 0; s < kViews; ++s)
    for (std::size_t t = 0; t < kViews; ++t) expected += (s != t && s + t >= 3) ? 1 : 0;
  ASSERT_EQ(problems.size(), expected);
  for (const Problem& p : problems) {
    EXPECT_NE(p.source, p.target);
    EXPECT_GE(p.overlap, 0.3);
    EXPECT_DOUBLE_EQ(p.overlap, 0.1 * double(p.source + p.target) + 0.05);
  }
}

TEST(Problems, ThesisProtocolBoundsAndUniformity) {
  ProblemSpec spec;
  spec.min_overlap = 0.0;
  spec.perturbations = 2000;
  const auto problems = make_problems(spec, kViews, overlaps(), centroids(), 7);
  ASSERT_EQ(problems.size(), 12u * 2000u);
  double angle_sum = 0, tx_sum = 0, tx2 = 0;
  Vec3d axis_sum = Vec3d::Zero();
  for (const Problem& p : problems) {
    const Vec3d t = p.T_init.topRightCorner<3, 1>();
    ASSERT_LE(t.cwiseAbs().maxCoeff(), 0.5);
    ASSERT_LE(p.rot_deg, 60.0 + 1e-9);
    ASSERT_NEAR(p.rot_deg, deg(p.T_init), 1e-12);
    ASSERT_NEAR(p.trans_m, t.norm(), 1e-15);
    angle_sum += p.rot_deg;
    tx_sum += t.x();
    tx2 += t.x() * t.x();
    axis_sum += Eigen::AngleAxisd(Mat3d(p.T_init.topLeftCorner<3, 3>())).axis();
  }
  const double n = double(problems.size());
  EXPECT_NEAR(angle_sum / n, 30.0, 5 * 60.0 / std::sqrt(12.0 * n));           // U[0, 60]
  EXPECT_NEAR(tx_sum / n, 0.0, 5 * 0.5 / std::sqrt(3.0 * n));                  // U[-0.5, 0.5]
  EXPECT_NEAR(tx2 / n, 0.25 / 3.0, 0.01);                                      // variance of U[-a, a] = a²/3
  EXPECT_LT((axis_sum / n).norm(), 0.03);                                      // axes uniform on the sphere
  // Reproducible for a seed, different for another.
  EXPECT_EQ(make_problems(spec, kViews, overlaps(), centroids(), 7)[123].T_init, problems[123].T_init);
  EXPECT_NE(make_problems(spec, kViews, overlaps(), centroids(), 8)[123].T_init, problems[123].T_init);
}

TEST(Problems, FontanaRotatesAboutTheSourceCentroid) {
  ProblemSpec spec;
  spec.protocol = "fontana";
  spec.apply_protocol_defaults();
  spec.min_overlap = 0.0;
  spec.perturbations = 500;
  const auto c = centroids();
  const auto problems = make_problems(spec, kViews, overlaps(), c, 3);
  Vec3d dir_sum = Vec3d::Zero();
  double z2 = 0;
  for (const Problem& p : problems) {
    const Vec3d centroid = c[p.source * kViews + p.target];
    // The centroid moves by exactly the sampled translation: T_init c = c + t, |t| in [0, 1].
    const Vec3d moved = p.T_init.topLeftCorner<3, 3>() * centroid + p.T_init.topRightCorner<3, 1>();
    const Vec3d shift = moved - centroid;
    ASSERT_LE(shift.norm(), 1.0 + 1e-12);
    ASSERT_LE(p.rot_deg, 30.0 + 1e-9);
    if (shift.norm() > 1e-6) {
      dir_sum += shift.normalized();
      z2 += std::pow(shift.normalized().z(), 2);
    }
  }
  const double n = double(problems.size());
  EXPECT_LT((dir_sum / n).norm(), 0.05);
  EXPECT_NEAR(z2 / n, 1.0 / 3.0, 0.02);  // uniform on the sphere: E[z²] = 1/3 (Fontana's quirk gives ≈ 1/2)
}

TEST(Problems, GridCrossesExactMagnitudes) {
  ProblemSpec spec;
  spec.protocol = "grid";
  spec.min_overlap = 0.5;  // s + t >= 5: (2,3), (3,2)
  spec.grid_rot_deg = {0, 10, 90};
  spec.grid_trans_m = {0.0, 0.3};
  const auto c = centroids();
  const auto problems = make_problems(spec, kViews, overlaps(), c, 0);
  ASSERT_EQ(problems.size(), 2u * 3u * 2u);
  for (std::size_t i = 0; i < problems.size(); ++i) {
    const Problem& p = problems[i];
    EXPECT_NEAR(p.rot_deg, spec.grid_rot_deg[(i / 2) % 3], 1e-9);
    const Vec3d centroid = c[p.source * kViews + p.target];
    const Vec3d moved = p.T_init.topLeftCorner<3, 3>() * centroid + p.T_init.topRightCorner<3, 1>();
    EXPECT_NEAR((moved - centroid).norm(), spec.grid_trans_m[i % 2], 1e-12);
  }
}

TEST(Problems, CsvRoundTripAndBadFiles) {
  test::TempDir dir("problems");
  ProblemSpec spec;
  spec.min_overlap = 0.0;
  spec.perturbations = 3;
  const auto problems = make_problems(spec, kViews, overlaps(), centroids(), 5);
  write_problems_csv(dir / "p.csv", problems);
  const auto back = read_problems_csv(dir / "p.csv");
  ASSERT_EQ(back.size(), problems.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].id, problems[i].id);
    EXPECT_EQ(back[i].source, problems[i].source);
    EXPECT_EQ(back[i].overlap, problems[i].overlap);
    EXPECT_LT((back[i].T_init - problems[i].T_init).cwiseAbs().maxCoeff(), 1e-15);
  }
  const std::string header = "id,source,target,overlap,t1,t2,t3,t4,t5,t6,t7,t8,t9,t10,t11,t12\n";
  std::ofstream(dir / "short.csv") << header << "0,1,2,0.5,1,0,0,0\n";
  std::ofstream(dir / "nan.csv") << header << "0,1,2,nan,1,0,0,0,0,1,0,0,0,0,1,0\n";
  std::ofstream(dir / "rot.csv") << header << "0,1,2,0.5,2,0,0,0,0,1,0,0,0,0,1,0\n";
  std::ofstream(dir / "neg.csv") << header << "0,-1,2,0.5,1,0,0,0,0,1,0,0,0,0,1,0\n";
  std::ofstream(dir / "nohead.csv") << "0,1,2,0.5,1,0,0,0,0,1,0,0,0,0,1,0\n";
  for (const char* f : {"short.csv", "nan.csv", "rot.csv", "neg.csv", "nohead.csv"}) {
    try {
      (void)read_problems_csv(dir / f);
      ADD_FAILURE() << f;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  }
  // A Fontana-style file (space-free CSV with only the Fontana columns) reads too.
  std::ofstream(dir / "fontana.csv") << header << "42,3,1,0.4062,1,0,0,0.5,0,1,0,0,0,0,1,0\n";
  const auto f = read_problems_csv(dir / "fontana.csv");
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].id, 42u);
  EXPECT_DOUBLE_EQ(f[0].trans_m, 0.5);
  ProblemSpec bad;
  bad.protocol = "nope";
  EXPECT_THROW(bad.validate(), Error);
  bad.protocol = "thesis";
  bad.min_overlap = 0.9;
  bad.max_overlap = 0.2;
  EXPECT_THROW(bad.validate(), Error);
}
