#include <gtest/gtest.h>

#include <mpic/impedance.hpp>

TEST(ImpedanceModel, DiscretizationsMatchTheirDefinition) {
  for (auto d : {mpic::Discretization::ZeroOrderHold, mpic::Discretization::ForwardEuler,
                 mpic::Discretization::SemiImplicitEuler}) {
    mpic::ImpedanceParameters p;
    p.discretization = d;
    const mpic::ImpedanceModel m(p, 0.01);
    Eigen::Vector3d pos(0.1, 0.2, 0.3), vel(1.0, -1.0, 0.5), acc(2.0, 3.0, -4.0);
    Eigen::Matrix<double, 9, 1> x;
    x << pos, vel, Eigen::Vector3d(1, 2, 3);
    const Eigen::Matrix<double, 9, 1> xn = m.A() * x + m.B() * acc;
    m.integrate(pos, vel, acc);
    EXPECT_LT((xn.head<3>() - pos).norm(), 1e-15);
    EXPECT_LT((xn.segment<3>(3) - vel).norm(), 1e-15);
    if (d == mpic::Discretization::SemiImplicitEuler) {  // Eq. 6: p+ = p + Ts v+
      EXPECT_NEAR(pos.x(), 0.1 + 0.01 * (1.0 + 0.01 * 2.0), 1e-15);
    }
  }
}

TEST(ImpedanceController, SettlesAtStaticDeflectionFOverK) {
  mpic::ImpedanceParameters p;  // K = 500 N/m in x
  mpic::ImpedanceController ic(p);
  ic.reset(Eigen::Vector3d::Zero());
  mpic::CartesianCommand c;
  for (int k = 0; k < 5000; ++k)
    ic.update(Eigen::Vector3d(10, 0, 0), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), c);
  EXPECT_NEAR(c.p.x(), 10.0 / 500.0, 1e-9);
}

TEST(ImpedanceController, HostileInputKeepsLastSample) {
  mpic::ImpedanceController ic(mpic::ImpedanceParameters{});
  ic.reset(Eigen::Vector3d::Zero());
  mpic::CartesianCommand c;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ic.update(Eigen::Vector3d(nan, 1e300, 0), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                      Eigen::Vector3d::Zero(), c),
            mpic::Status::InvalidInput);
  EXPECT_TRUE(c.p.allFinite() && c.v.allFinite());
}
