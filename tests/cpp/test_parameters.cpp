#include <gtest/gtest.h>

#include <functional>
#include <mpic/errors.hpp>
#include <mpic/mpic.hpp>
#include <string>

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
        InvalidCase{"Ts_zero", [](auto& p) { p.impedance.Ts = 0.0; }, "impedance.Ts = 0"},
        InvalidCase{"Ts_negative", [](auto& p) { p.impedance.Ts = -0.002; }, "impedance.Ts = -0.002"},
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
        InvalidCase{"tolerance", [](auto& p) { p.solver.tolerance = -1.0; }, "solver.tolerance = -1"},
        InvalidCase{"soft_penalty", [](auto& p) { p.solver.soft_penalty = 0.0; }, "solver.soft_penalty = 0"}),
    [](const auto& info) { return info.param.name; });

TEST(Parameters, DefaultsArePaperExperimentValues) {
  const mpic::MpicParameters p;
  EXPECT_EQ(p.impedance.Ts, 0.002);
  EXPECT_EQ(p.Np, 10);
  EXPECT_EQ(p.impedance.M, Eigen::Vector3d(5, 5, 5));
  EXPECT_EQ(p.impedance.D, Eigen::Vector3d(100, 100, 31.6));
  EXPECT_EQ(p.impedance.K, Eigen::Vector3d(500, 500, 50));
  EXPECT_NO_THROW(p.validate());
}

TEST(Parameters, BackendAndDiscretizationNames) {
  EXPECT_EQ(mpic::qpBackendFromString("eiquadprog"), mpic::QpBackend::Eiquadprog);
  EXPECT_EQ(mpic::discretizationFromString("forward_euler"), mpic::Discretization::ForwardEuler);
  EXPECT_THROW(mpic::qpBackendFromString("gurobi"), mpic::MpicError);
}

}  // namespace
