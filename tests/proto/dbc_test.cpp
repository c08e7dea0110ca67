// DBC parser and compiled signal decoding (rig/proto/dbc.h).
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "rig/base/input_error.h"
#include "rig/proto/dbc.h"

using namespace rig::proto::dbc;

namespace {
// Test-side encoders, written from the DBC convention bit by bit (not from
// the decoder's byte arithmetic): Intel walks up from the LSB at the start
// bit; Motorola walks from the MSB at the start bit down within a byte,
// then on to bit 7 of the next byte.
void put_intel(uint8_t* d, unsigned start, unsigned len, uint64_t v) {
  for (unsigned i = 0; i < len; ++i) {
    const unsigned pos = start + i;
    const uint8_t bit = static_cast<uint8_t>(1u << (pos % 8));
    d[pos / 8] = static_cast<uint8_t>(((v >> i) & 1) ? d[pos / 8] | bit : d[pos / 8] & ~bit);
  }
}
void put_motorola(uint8_t* d, unsigned start, unsigned len, uint64_t v) {
  unsigned pos = start;
  for (unsigned i = 0; i < len; ++i) {
    const uint64_t b = (v >> (len - 1 - i)) & 1;
    const uint8_t bit = static_cast<uint8_t>(1u << (pos % 8));
    d[pos / 8] = static_cast<uint8_t>(b ? d[pos / 8] | bit : d[pos / 8] & ~bit);
    pos = pos % 8 == 0 ? pos + 15 : pos - 1;
  }
}
std::string error_of(const std::string& text, const std::string& file = "t.dbc") {
  try {
    parse_dbc(text, file);
  } catch (const rig::InputError& e) {
    return e.what();
  }
  return "";
}
const char* kHeader = "VERSION \"\"\nNS_ :\n\tCM_\n\tBA_\nBS_:\nBU_: A B\n";
}  // namespace

TEST(Dbc, ReadsOurImuDbc) {
  const Database db = read_dbc(RIG_SOURCE_DIR "/proto/imu.dbc");
  EXPECT_EQ(db.version, "rig-imu-can/1");
  ASSERT_EQ(db.messages.size(), 5u);
  EXPECT_EQ(db.nodes, (std::vector<std::string>{"IMU", "RIGD"}));
  const Message* m = db.message("IMU_SAMPLE");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->id, 259u);
  EXPECT_FALSE(m->extended);
  EXPECT_EQ(m->size, 8u);
  EXPECT_EQ(m->transmitter, "IMU");
  const Signal* t = m->signal("time_us");
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->start_bit, 16u);
  EXPECT_EQ(t->length, 32u);
  EXPECT_FALSE(t->is_signed);
  EXPECT_EQ(t->unit, "us");
  EXPECT_EQ(t->receivers, (std::vector<std::string>{"RIGD"}));
  EXPECT_NE(t->comment.find("wraps at 2^32"), std::string::npos);
  const Signal* th = db.message("IMU_DTHETA_XY")->signal("dtheta_x");
  EXPECT_EQ(th->factor, 0x1p-39);  // the decimal in the file is 2^-39 to the last bit
  EXPECT_TRUE(th->is_signed);
  EXPECT_EQ(m->cycle_time_ms(), 0.0);  // BA_DEF_DEF_ applied
  EXPECT_NE(db.comment.find("rig-imu-can/1"), std::string::npos);
}

TEST(Dbc, ReadsTheSectionsRealFilesUse) {
  const Database db = read_dbc(RIG_TEST_DATA_DIR "/dbc/acme-motorola.dbc");
  ASSERT_EQ(db.messages.size(), 2u);
  const Message& a = *db.message("ACME_ACCEL");
  EXPECT_EQ(a.cycle_time_ms(), 10.0);
  EXPECT_EQ(db.message("ACME_GYRO")->attributes.at("GenMsgSendType"), "Cyclic");  // ENUM index 0
  EXPECT_EQ(a.attributes.at("GenMsgSendType"), "NotUsed");                        // default
  EXPECT_EQ(db.attributes.at("BusType"), "CAN");
  EXPECT_EQ(a.senders, (std::vector<std::string>{"ACME_IMU", "Logger"}));
  EXPECT_NE(db.comment.find("big-endian.\nTwo frames"), std::string::npos);  // multi-line CM_
  ASSERT_EQ(db.value_tables.at("PageNames").size(), 2u);
  const Signal& page = *a.signal("page");
  EXPECT_TRUE(page.is_multiplexer);
  EXPECT_EQ(page.order, ByteOrder::motorola);
  ASSERT_EQ(page.values.size(), 2u);
  EXPECT_EQ(page.values[0], (std::pair<int64_t, std::string>{1, "Temperature"}));
  const Signal& temp = *a.signal("temperature");
  EXPECT_EQ(temp.mux_switch, "page");
  ASSERT_EQ(temp.mux_values.size(), 1u);
  EXPECT_EQ(temp.mux_values[0].lo, 1u);

  const Database fd = read_dbc(RIG_TEST_DATA_DIR "/dbc/ximu-fd.dbc");
  const Message& f = fd.messages.at(0);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 2566918144u - 0x80000000u);
  EXPECT_EQ(f.size, 64u);
  EXPECT_TRUE(f.fd());
  EXPECT_EQ(f.signal("dth_x_1")->type, ValueType::float32);
  EXPECT_EQ(f.signal("time_us")->type, ValueType::integer);
  EXPECT_EQ(f.signal("temp")->unit,
            "\xC2\xB0"
            "C");
}

TEST(Dbc, ExtendedMultiplexingAndSkippedSections) {
  const std::string text = std::string(kHeader) +
                           "BO_ 2147485696 MUX: 8 A\n"  // 0x800 | bit 31
                           " SG_ top M : 0|8@1+ (1,0) [0|0] \"\" B\n"
                           " SG_ inner m1M : 8|8@1+ (1,0) [0|0] \"\" B\n"
                           " SG_ leaf m7 : 16|16@1- (0.5,1) [0|0] \"\" B\n"
                           " SG_ wide m2 : 16|16@1+ (1,0) [0|0] \"\" B\n"
                           "EV_ Env: 0 [0|1] \"\" 0 1 DUMMY_NODE_VECTOR0 Vector__XXX;\n"
                           "ENVVAR_DATA_ Env: 4;\n"
                           "SIG_GROUP_ 2147485696 G 1 : top inner;\n"
                           "BA_DEF_REL_ BU_SG_REL_ \"X\" INT 0 1;\n"
                           "SG_MUL_VAL_ 2147485696 inner top 1-1;\n"
                           "SG_MUL_VAL_ 2147485696 leaf inner 5-7, 9-9;\n";
  const Database db = parse_dbc(text, "mux.dbc");
  const Message& m = db.messages.at(0);
  EXPECT_TRUE(m.extended);
  EXPECT_EQ(m.id, 0x800u);
  const CompiledSignal leaf = compile_signal(db, m, *m.signal("leaf"));
  const CompiledSignal wide = compile_signal(db, m, *m.signal("wide"));
  EXPECT_EQ(leaf.mux_depth, 2);
  uint8_t d[8] = {1, 6, 0xFE, 0xFF, 0, 0, 0, 0};  // top 1, inner 6, leaf raw -2
  EXPECT_TRUE(leaf.present(d));
  EXPECT_DOUBLE_EQ(leaf.physical(d), -2 * 0.5 + 1);
  EXPECT_FALSE(wide.present(d));
  d[1] = 8;  // inner outside 5-7, 9-9
  EXPECT_FALSE(leaf.present(d));
  d[1] = 9;
  EXPECT_TRUE(leaf.present(d));
  d[0] = 0;  // top no longer selects inner
  EXPECT_FALSE(leaf.present(d));
}

TEST(Dbc, IntelAndMotorolaFieldsMatchTheConventionBitForBit) {
  // Every start bit and length that fits a 16-byte frame, both orders,
  // signed and unsigned: the decoder returns what the bitwise encoder wrote.
  uint64_t seed = 0x9E3779B97F4A7C15ull;
  int checked = 0;
  for (int order = 0; order < 2; ++order)
    for (unsigned len = 1; len <= 64; ++len)
      for (unsigned start = 0; start < 128; ++start) {
        Signal s;
        s.name = "s";
        s.start_bit = start;
        s.length = len;
        s.order = order ? ByteOrder::motorola : ByteOrder::intel;
        BitField f;
        try {
          f = bit_field(s, 16, "x.dbc");
        } catch (const rig::InputError&) {
          continue;  // does not fit: checked in Errors below
        }
        seed = seed * 6364136223846793005ull + 1442695040888963407ull;
        const uint64_t mask = len == 64 ? ~0ull : (1ull << len) - 1;
        const uint64_t v = seed & mask;
        uint8_t d[16];
        std::memset(d, 0xA5, sizeof d);  // neighbours set: the mask must cut them off
        if (order)
          put_motorola(d, start, len, v);
        else
          put_intel(d, start, len, v);
        ASSERT_EQ(f.extract(d), v)
            << (order ? "Motorola" : "Intel") << " start " << start << " len " << len;
        ++checked;
      }
  EXPECT_GT(checked, 10000);
}

TEST(Dbc, SignedFloatAndDoubleValues) {
  const std::string text = std::string(kHeader) +
                           "BO_ 1 F: 16 A\n"
                           " SG_ s12 : 0|12@1- (0.25,-1) [0|0] \"\" B\n"
                           " SG_ m12 : 23|12@0- (1,0) [0|0] \"\" B\n"
                           " SG_ f : 32|32@1- (2,0) [0|0] \"\" B\n"
                           " SG_ d : 64|64@1- (1,0) [0|0] \"\" B\n"
                           "SIG_VALTYPE_ 1 f : 1;\n"
                           "SIG_VALTYPE_ 1 d : 2;\n";
  const Database db = parse_dbc(text, "f.dbc");
  const Message& m = db.messages.at(0);
  uint8_t d[16] = {};
  put_intel(d, 0, 12, 0xFFF);      // -1
  put_motorola(d, 23, 12, 0x800);  // -2048
  const float fv = -3.5f;
  std::memcpy(d + 4, &fv, 4);
  const double dv = 1.0 / 3.0;
  std::memcpy(d + 8, &dv, 8);
  EXPECT_EQ(compile_signal(db, m, *m.signal("s12")).physical(d), -1 * 0.25 - 1);
  EXPECT_EQ(compile_signal(db, m, *m.signal("m12")).physical(d), -2048);
  EXPECT_EQ(compile_signal(db, m, *m.signal("f")).physical(d), -7.0);
  EXPECT_EQ(compile_signal(db, m, *m.signal("d")).physical(d), dv);
  const CompiledSignal s12 = compile_signal(db, m, *m.signal("s12"));
  EXPECT_EQ(s12.physical_min(), -2048 * 0.25 - 1);
  EXPECT_EQ(s12.physical_max(), 2047 * 0.25 - 1);
}

TEST(Dbc, AcceptsAUtf8ByteOrderMark) {
  const Database db = parse_dbc("\xEF\xBB\xBFVERSION \"x\"\nBO_ 1 X: 8 A\n", "bom.dbc");
  EXPECT_EQ(db.version, "x");
  EXPECT_EQ(db.messages.size(), 1u);
}

TEST(Dbc, BadFilesNameFileLineAndFix) {
  const std::string h(kHeader);  // 7 lines
  struct Case {
    std::string text, want;
  } cases[] = {
      {h + "BO_ 1 X: 8 A\n SG_ a : 0|8@2+ (1,0) [0|0] \"\" B\n", "t.dbc:8: the byte order"},
      {h + "BO_ 1 X: 8 A\n SG_ a : 0|8@1* (1,0) [0|0] \"\" B\n", "t.dbc:8: unexpected character"},
      {h + "BO_ 1 X: 8 A\n SG_ a : 0|8@1+ (1 0) [0|0] \"\" B\n", "t.dbc:8: expected ','"},
      {h + "BO_ 1 X: 8 A\n SG_ a : 60|8@1+ (1,0) [0|0] \"\" B\n",
       "t.dbc:8: signal a (start bit 60"},
      {h + "BO_ 1 X: 8 A\n SG_ a : 0|65@1+ (1,0) [0|0] \"\" B\n", "t.dbc:8: the signal length 65"},
      {h + "BO_ 1 X: 8 A\n SG_ a : 0|16@1+ (1,0) [0|0] \"\" B\nSIG_VALTYPE_ 1 a : 1;\n",
       "t.dbc:9: signal a is 16 bits but SIG_VALTYPE_ 1"},
      {h + "BO_ 1 X: 8 A\nSIG_VALTYPE_ 1 zz : 1;\n", "t.dbc:8: SIG_VALTYPE_ names signal zz"},
      {h + "BO_ 2048 X: 8 A\n", "t.dbc:7: message X: id 2048 is beyond 11 bits"},
      {h + "BO_ 1 X: 8 A\nBO_ 1 Y: 8 A\n", "t.dbc:8: message Y: id 1 is already message X"},
      {h + "BO_ 1 X: 65 A\n", "t.dbc:7: the message's size in bytes 65 is out of range"},
      {h + "BO_ 1 X: 8 A\n SG_ a m1 : 0|8@1+ (1,0) [0|0] \"\" B\n",
       "t.dbc:8: signal a is multiplexed (m1) but message X has no multiplexer"},
      {h + "CM_ \"open\n\n", "t.dbc:7: string not closed"},
      {h + "CM_ BO_ 1 \"x\"\nBO_ 1 X: 8 A\n", "t.dbc:8: expected ';' to end CM_"},
      {h + " SG_ a : 0|8@1+ (1,0) [0|0] \"\" B\n", "t.dbc:7: SG_ a comes before any BO_"},
      {h + "42\n", "t.dbc:7: expected a section keyword"},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_EQ(e.rfind(c.want, 0), 0u) << "got: " << e << "\nwant: " << c.want;
    EXPECT_NE(e.find(';'), std::string::npos) << e;  // "problem; fix"
  }
  try {
    read_dbc("/nonexistent/x.dbc");
    FAIL();
  } catch (const rig::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.dbc: cannot read"), std::string::npos);
  }
}
