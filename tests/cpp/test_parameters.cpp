#include <gtest/gtest.h>

#include <functional>
#include <mpic/errors.hpp>
#include <mpic/mpic.hpp>
#include <string>
#include <vector>

namespace {

struct InvalidCase {
  std::string name;
  std::function<void(mpic::MpicParameters&)> corrupt;
  std::string expected;  // substring of the message: the field
};

class InvalidParameter : public ::testing::TestWithParam<InvalidCase> {};

TEST_P(InvalidParameter, ThrowsNamingTheField) {
  mpic::MpicParameters p;
  GetParam().corrupt(p);
  try {
    mpic::Mpic m(p);
    FAIL() << "no error for " << GetParam().name;
  } catch (const mpic::MpicError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(GetParam().expected), std::string::npos) << what;
    EXPECT_NE(what.find("must"), std::string::npos) << what;  // says what is allowed
  }
}

const double nan = std::numeric_limits<double>::quiet_NaN();

INSTANTIATE_TEST_SUITE_P(
    Each, InvalidParameter,
    ::testing::Values(
        InvalidCase{"M_zero", [](auto& p) { p.impedance.M[0] = 0.0; }, "impedance.M[0] = 0"},
        InvalidCase{"M_negative", [](auto& p) { p.impedance.M[2] = -1.0; }, "impedance.M[2] = -1"},
        InvalidCase{"D_zero", [](auto& p) { p.impedance.D[1] = 0.0; }, "impedance.D[1] = 0"},
        InvalidCase{"K_negative", [](auto& p) { p.impedance.K[0] = -5.0; }, "impedance.K[0] = -5"},
        InvalidCase{"K_nan", [](auto& p) { p.impedance.K[1] = nan; }, "impedance.K[1]"},
        InvalidCase{"Np_zero", [](auto& p) { p.Np = 0; }, "Np = 0"},
        InvalidCase{"R_not_pd", [](auto& p) { p.R(1, 1) = -1.0; }, "R = "},
        InvalidCase{"R_zero", [](auto& p) { p.R.setZero(); }, "R = "},
        InvalidCase{"R_asym", [](auto& p) { p.R(0, 1) = 0.5; }, "symmetric"},
        InvalidCase{"position_lower_above_upper",
                    [](auto& p) {
                      p.constraints.position_lower[0] = 0.2;
                      p.constraints.position_upper[0] = 0.1;
                    },
                    "constraints.position_lower[0] = 0.2"},
        InvalidCase{"velocity_lower_above_upper",
                    [](auto& p) {
                      p.constraints.velocity_lower[2] = 0.01;
                      p.constraints.velocity_upper[2] = -0.01;
                    },
                    "constraints.velocity_lower[2]"},
        InvalidCase{"position_upper_nan", [](auto& p) { p.constraints.position_upper[1] = nan; },
                    "constraints.position_upper[1]"},
        InvalidCase{"halfspace_zero_normal",
                    [](auto& p) {
                      p.constraints.halfspaces.push_back({Eigen::Vector3d::Zero(), 0.1});
                    },
                    "constraints.halfspaces[0].n"},
        InvalidCase{"halfspace_inf_offset",
                    [](auto& p) {
                      p.constraints.halfspaces.push_back({Eigen::Vector3d::UnitX(), mpic::kInf});
                    },
                    "constraints.halfspaces[0].d"},
        InvalidCase{"max_iterations", [](auto& p) { p.solver.max_iterations = 0; }, "solver.max_iterations = 0"},
        InvalidCase{"soft_penalty", [](auto& p) { p.solver.soft_penalty = 0.0; }, "solver.soft_penalty = 0"}),
    [](const auto& info) { return info.param.name; });

TEST(Parameters, PeriodIsCheckedWhereItIsUsed) {
  const mpic::MpicParameters p;
  for (double bad : {0.0, -0.002, 2.0, nan}) {
    try {
      mpic::Mpic m(p, bad);
      FAIL() << bad;
    } catch (const mpic::MpicError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("period = ", 0), 0u) << e.what();
    }
  }
  EXPECT_EQ(mpic::Mpic(p, 0.01).period(), 0.01);
}

TEST(Parameters, FieldTableGivesMembersDefaultsAndChecks) {
  // The table of a struct is its one definition: the visitor sees every member in order, with its range.
  std::vector<std::string> names;
  mpic::SolverParameters::visitFields(
      [&](const char* name, auto, const mpic::Range&, const char*, const char*) { names.emplace_back(name); });
  EXPECT_EQ(names, (std::vector<std::string>{"backend", "max_iterations", "work_rate", "time_budget_us",
                                             "time_budget_margin_us", "warm_start", "skip_when_inactive", "split_axes",
                                             "interior_point_horizon", "interior_point_after", "interior_point_probe",
                                             "interior_point_first_horizon", "soft_constraints", "soft_interior_point",
                                             "soft_penalty"}));
  mpic::MpicParameters p;
  p.solver.soft_penalty = -2.0;
  try {
    p.validate("mpic");
    FAIL();
  } catch (const mpic::MpicError& e) {
    EXPECT_STREQ(e.what(), "mpic.solver.soft_penalty = -2: must be finite and > 0");
  }
  EXPECT_EQ(mpic::Range::above(0).orInf().describe(), "must be > 0 (inf = off)");
  EXPECT_EQ(mpic::Range::closed(1, 200).describe(), "must be finite and in [1, 200]");
  EXPECT_TRUE(mpic::Range::above(0).orInf().accepts(mpic::kInf));
  EXPECT_FALSE(mpic::Range::above(0).accepts(mpic::kInf));
  EXPECT_STREQ(mpic::toString(mpic::QpBackend::Dual), "dual");
}

TEST(Parameters, PrintableAndComparable) {
  mpic::MpicParameters a, b;
  EXPECT_TRUE(a == b);
  b.constraints.halfspaces.push_back({Eigen::Vector3d::UnitZ(), 0.1});
  EXPECT_TRUE(a != b);
  const std::string s = mpic::toString(b.constraints);
  EXPECT_NE(s.find("position_upper=[inf, inf, inf]"), std::string::npos) << s;
  EXPECT_NE(s.find("halfspaces=[{n=[0, 0, 1], d=0.1}]"), std::string::npos) << s;
  EXPECT_NE(mpic::toString(a.impedance).find("discretization='zoh'"), std::string::npos);
}

TEST(Parameters, DefaultsArePaperExperimentValues) {
  const mpic::MpicParameters p;
  EXPECT_EQ(mpic::kDefaultPeriod, 0.002);
  EXPECT_EQ(p.Np, 10);
  EXPECT_EQ(p.impedance.M, Eigen::Vector3d(5, 5, 5));
  EXPECT_EQ(p.impedance.D, Eigen::Vector3d(100, 100, 31.6));
  EXPECT_EQ(p.impedance.K, Eigen::Vector3d(500, 500, 50));
  EXPECT_NO_THROW(p.validate());
}

TEST(Parameters, BackendAndDiscretizationNames) {
  EXPECT_EQ(mpic::enumFromString<mpic::QpBackend>("eiquadprog", "solver.backend"), mpic::QpBackend::Eiquadprog);
  EXPECT_EQ(mpic::enumFromString<mpic::Discretization>("forward_euler", "impedance.discretization"),
            mpic::Discretization::ForwardEuler);
  EXPECT_THROW(mpic::enumFromString<mpic::QpBackend>("gurobi", "solver.backend"), mpic::MpicError);
}

}  // namespace
