#include "mpic/log.hpp"

#include <type_traits>

namespace mpic {

namespace {

template <class T>
constexpr int widthOf(int joints) {
  if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>)
    return 1;
  else if constexpr (T::SizeAtCompileTime == Eigen::Dynamic)
    return joints;  // a joint-space vector
  else
    return T::SizeAtCompileTime;
}

template <class T>
void put(const T& v, Eigen::Ref<Eigen::VectorXd>& row, int& i) {
  if constexpr (std::is_enum_v<T>) {
    row[i++] = static_cast<double>(static_cast<int>(v));
  } else if constexpr (std::is_arithmetic_v<T>) {
    row[i++] = static_cast<double>(v);
  } else {
    row.segment(i, v.size()) = v;
    i += static_cast<int>(v.size());
  }
}

}  // namespace

std::vector<LogField> logLayout(int joints) {
  std::vector<LogField> l;
  const ControllerOutput o;  // the accessors are expressions of `o`
#define MPIC_LOG_ADD(name, expr, unit, doc) \
  l.push_back({#name, widthOf<std::decay_t<decltype(expr)>>(joints), unit, doc});
  MPIC_LOG_FIELDS(MPIC_LOG_ADD)
#undef MPIC_LOG_ADD
  return l;
}

int logWidth(int joints) {
  int w = 0;
  for (const auto& f : logLayout(joints)) w += f.width;
  return w;
}

void logRow(const ControllerOutput& o, Eigen::Ref<Eigen::VectorXd> row) {
  int i = 0;
#define MPIC_LOG_PUT(name, expr, unit, doc) put(expr, row, i);
  MPIC_LOG_FIELDS(MPIC_LOG_PUT)
#undef MPIC_LOG_PUT
}

}  // namespace mpic
