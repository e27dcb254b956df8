// The admit-an-exchange check the estimators share (estimator.hpp).
#include <gtest/gtest.h>

#include <cstdint>

#include "chronoscan/sync/estimator.hpp"

namespace cs = chronoscan::sync;

namespace {

constexpr std::int64_t kServer = 1'700'000'000'000'000'000;
constexpr std::int64_t kClient = 1'000'000'000'000;

cs::Exchange at(std::int64_t s_ns, std::int64_t rtt_ns = 1'000'000) {
  return cs::Exchange{cs::ClientTime::from_ns(kClient + s_ns - rtt_ns / 2),
                      cs::ServerTime::from_ns(kServer + s_ns),
                      cs::ServerTime::from_ns(kServer + s_ns + 10'000),
                      cs::ClientTime::from_ns(kClient + s_ns + rtt_ns / 2 + 10'000)};
}

}  // namespace

TEST(AdmitExchange, RefusesInvalidOutOfOrderAndOutOfRange) {
  cs::ReferenceFrame frame;
  cs::ServerOrder order;
  auto bad = at(0);
  std::swap(bad.client_send, bad.client_recv);
  EXPECT_EQ(cs::admit_exchange(frame, bad, &order).status, cs::UpdateStatus::kInvalid);
  EXPECT_FALSE(frame.is_set()) << "a refused exchange does not set the reference";

  const auto first = cs::admit_exchange(frame, at(1'000'000'000), &order);
  ASSERT_TRUE(first.accepted());
  ASSERT_TRUE(first.points.has_value());
  EXPECT_TRUE(frame.is_set());
  order.advance(at(1'000'000'000));

  const auto early = cs::admit_exchange(frame, at(500'000'000), &order);
  EXPECT_EQ(early.status, cs::UpdateStatus::kOutOfOrder);
  EXPECT_EQ(early.refusal().status, cs::UpdateStatus::kOutOfOrder);
  EXPECT_EQ(early.refusal().event, cs::SyncEvent::kNone);
  // Without an order to keep, an early exchange is fine.
  EXPECT_TRUE(cs::admit_exchange(frame, at(500'000'000)).accepted());

  // Readings ~100 years from the reference do not fit the frame.
  const std::int64_t century = std::int64_t{100} * 365 * 86'400 * 1'000'000'000;
  auto far = at(0);
  far.server_recv = cs::ServerTime::from_ns(kServer - century);
  far.server_send = cs::ServerTime::from_ns(kServer - century + 10'000);
  EXPECT_EQ(cs::admit_exchange(frame, far).status, cs::UpdateStatus::kOutOfRange);
}
