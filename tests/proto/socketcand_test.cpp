// socketcand framing (rig/proto/socketcand.h): the server writes messages
// back to back as the real socketcand does; the receiver takes both that
// and messages with whitespace between them.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "rig/proto/socketcand.h"

using namespace rig::proto;

namespace {
CanFrame frame(uint32_t id, std::vector<uint8_t> bytes, bool extended = false) {
  CanFrame f;
  f.id = id;
  f.flags = extended ? CanFrame::kExtended : 0;
  f.len = static_cast<uint8_t>(bytes.size());
  for (size_t i = 0; i < bytes.size(); ++i) f.data[i] = bytes[i];
  return f;
}

std::vector<CanFrame> parse_all(const std::string& text) {
  std::vector<CanFrame> out;
  size_t pos = 0;
  for (;;) {
    std::string_view msg;
    const auto s = scd::next_message(text.data() + pos, text.size() - pos, msg);
    pos += s.consumed;
    if (!s.found) break;
    CanFrame f;
    if (scd::parse_frame(msg, f)) out.push_back(f);
  }
  return out;
}
}  // namespace

TEST(SocketcandFraming, FrameMessageEndsAtTheBracketAsTheRealDaemonSendsIt) {
  char buf[scd::kMaxMessage];
  const size_t n = scd::format_frame(buf, frame(0x123, {0x11, 0x22, 0xAB}), 1'700'000'000'123456);
  EXPECT_EQ(std::string(buf, n), "< frame 123 1700000000.123456 1122AB >");
  const size_t m = scd::format_frame(buf, frame(0x1ABCDE0, {}, true), 5);
  EXPECT_EQ(std::string(buf, m), "< frame 01ABCDE0 0.000005  >");
}

TEST(SocketcandFraming, ReceiverAcceptsBackToBackAndSpacedMessages) {
  const auto a = frame(0x100, {1, 2, 3, 4, 5, 6, 7, 8});
  const auto b = frame(0x1FFFFFFF, {0xFF}, true);
  char buf[2][scd::kMaxMessage];
  const std::string ma(buf[0], scd::format_frame(buf[0], a, 1));
  const std::string mb(buf[1], scd::format_frame(buf[1], b, 2));
  for (const std::string& text :
       {ma + mb + ma,                    // as rigsim serve sends now
        ma + " " + mb + " " + ma + " ",  // as it sent before (and other servers)
        ma + "\n" + mb + "\r\n" + ma}) {
    const auto got = parse_all(text);
    ASSERT_EQ(got.size(), 3u) << text;
    EXPECT_EQ(got[0], a);
    EXPECT_EQ(got[1], b);
    EXPECT_EQ(got[2], a);
  }
}
