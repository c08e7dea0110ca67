#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "rig/proto/modbus_map.h"
#include "rig/proto/word_codec.h"

using namespace rig::proto;

TEST(WordCodec, Float123456IsTheDocumentedBitPatternInBothOrders) {
  // GIVEN 123456.0f, whose IEEE-754 pattern is 0x47F12000
  uint16_t r[2];
  // WHEN encoded high word first THEN registers read 0x47F1, 0x2000
  put_f32(r, 123456.0f, WordOrder::high_first);
  EXPECT_EQ(r[0], 0x47F1);
  EXPECT_EQ(r[1], 0x2000);
  EXPECT_EQ(get_f32(r, WordOrder::high_first), 123456.0f);
  // WHEN encoded low word first THEN the words swap
  put_f32(r, 123456.0f, WordOrder::low_first);
  EXPECT_EQ(r[0], 0x2000);
  EXPECT_EQ(r[1], 0x47F1);
  EXPECT_EQ(get_f32(r, WordOrder::low_first), 123456.0f);
}

TEST(WordCodec, FloatsRoundTripBitExactIncludingSpecials) {
  const float values[] = {0.0f,
                          -0.0f,
                          1.0f,
                          -1.5f,
                          1e-45f,
                          3.4028235e38f,
                          std::numeric_limits<float>::infinity(),
                          std::numeric_limits<float>::denorm_min(),
                          0.1f,
                          -123456.789f};
  for (auto o : {WordOrder::high_first, WordOrder::low_first}) {
    for (float v : values) {
      uint16_t r[2];
      put_f32(r, v, o);
      EXPECT_EQ(std::bit_cast<uint32_t>(get_f32(r, o)), std::bit_cast<uint32_t>(v)) << v;
    }
    uint16_t r[2];
    put_f32(r, std::numeric_limits<float>::quiet_NaN(), o);
    EXPECT_TRUE(std::isnan(get_f32(r, o)));
  }
}

TEST(WordCodec, SignedAndSixtyFourBitRoundTrip) {
  for (auto o : {WordOrder::high_first, WordOrder::low_first}) {
    uint16_t r[4];
    for (int32_t v :
         {0, 1, -1, std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max()}) {
      put_i32(r, v, o);
      EXPECT_EQ(get_i32(r, o), v);
    }
    for (int64_t v : {int64_t{0}, int64_t{-1}, std::numeric_limits<int64_t>::min(),
                      std::numeric_limits<int64_t>::max(), int64_t{0x0102030405060708}}) {
      put_i64(r, v, o);
      EXPECT_EQ(get_i64(r, o), v);
    }
  }
  uint16_t r[4];
  put_u64(r, 0x0102030405060708ull, WordOrder::high_first);
  EXPECT_EQ(r[0], 0x0102);
  EXPECT_EQ(r[3], 0x0708);
  put_u64(r, 0x0102030405060708ull, WordOrder::low_first);
  EXPECT_EQ(r[0], 0x0708);
  EXPECT_EQ(r[3], 0x0102);
}

TEST(WordCodec, WordOrderNamesParse) {
  EXPECT_EQ(parse_word_order("high-first"), WordOrder::high_first);
  EXPECT_EQ(parse_word_order("cdab"), WordOrder::low_first);
  EXPECT_FALSE(parse_word_order("middle").has_value());
}

TEST(ModbusMap, AngleCountsResolveBetterThanATenthArcsecondOverManyTurns) {
  const double arcsec = M_PI / 180.0 / 3600.0;
  EXPECT_LT(mb::kRadPerCount, 0.001 * arcsec);
  // GIVEN angles up to 1000 turns WHEN encoded and decoded THEN error < 0.001 arcsec
  for (double a : {0.0, 0.1 * arcsec, -123.456 * M_PI / 180, 1000 * 2 * M_PI + 0.3}) {
    EXPECT_NEAR(mb::angle_rad_from_counts(mb::angle_counts_from_rad(a)), a, 0.001 * arcsec);
  }
  EXPECT_EQ(mb::angle_counts_from_rad(2 * M_PI), int64_t{1} << 32);
}

TEST(ModbusMap, StatusAndFaultTextIsReadable) {
  EXPECT_EQ(mb::axis_status_text(mb::kStInPosition | mb::kStHomed), "in_position,homed");
  EXPECT_EQ(mb::axis_status_text(0), "-");
  EXPECT_EQ(mb::fault_code_name(mb::kFaultWatchdog), "communication watchdog lapsed");
  EXPECT_EQ(mb::fault_code_name(99), "vendor fault 99");
}
