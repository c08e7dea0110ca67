#include <gtest/gtest.h>

#include <stdexcept>

#include "rig/proto/canopen.h"

using namespace rig::proto;
using namespace rig::proto::canopen;

TEST(CanopenSdo, ExpeditedSizesOneToFourRoundTrip) {
  for (uint8_t size = 1; size <= 4; ++size) {
    // GIVEN a value that fills every byte a size could carry
    const uint32_t value = 0xA1B2C3D4u;
    const uint32_t kept = size == 4 ? value : value & ((1u << (8 * size)) - 1);
    // WHEN encoded as a download request and parsed by the server
    SdoRequest q;
    ASSERT_TRUE(parse_sdo_request(sdo_download_request(5, 0x607A, 2, value, size), q));
    // THEN the size and the low `size` bytes come back, the rest of the frame is 0
    EXPECT_EQ(q.size, size);
    EXPECT_EQ(q.value, kept);
    EXPECT_EQ(q.index, 0x607A);
    EXPECT_EQ(q.sub, 2);
    // AND the same for an upload answer parsed by the client
    const CanFrame f = sdo_upload_response(5, 0x6064, 0, value, size);
    for (int i = 4 + size; i < 8; ++i) EXPECT_EQ(f.data[i], 0) << "byte " << i;
    const auto r = parse_sdo_response(f);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->size, size);
    EXPECT_EQ(r->value, kept);
  }
}

TEST(CanopenSdo, EncodersRefuseASizeThatDoesNotFitAnExpeditedFrame) {
  // 0 and 5.. bytes cannot be sent expedited: the old encoders shifted a
  // negative count (5) and wrote past data[7] (above 4).
  for (const uint8_t size : {uint8_t{0}, uint8_t{5}, uint8_t{8}, uint8_t{255}}) {
    EXPECT_THROW(sdo_download_request(1, 0x6040, 0, 0xFFFFFFFFu, size), std::invalid_argument)
        << "size " << int{size};
    EXPECT_THROW(sdo_upload_response(1, 0x6041, 0, 0xFFFFFFFFu, size), std::invalid_argument)
        << "size " << int{size};
  }
}

TEST(CanopenSdo, RefusalNamesTheSizeAndTheFix) {
  try {
    sdo_download_request(1, 0x6040, 0, 0, 5);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("size 5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1, 2, 3 or 4"), std::string::npos) << e.what();
  }
}
