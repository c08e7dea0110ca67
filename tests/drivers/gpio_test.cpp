#include <gtest/gtest.h>

#include "rig/drivers/error.h"
#include "rig/drivers/gpio.h"

using namespace rig::drivers;

TEST(Gpio, MissingChipIsAClearError) {
  try {
    open_gpio("gpiochip97:estop=17,interlock=18,ready=20");
    FAIL() << "expected DriverError";
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open chip \"gpiochip97\""), std::string::npos)
        << e.what();
  }
}

TEST(Gpio, NoneIsSafeAndEmulatedFollowsTheTest) {
  auto none = open_gpio("none");
  EXPECT_FALSE(none->estop_asserted());
  EXPECT_TRUE(none->interlock_closed());
  EmulatedGpio g;
  g.set_estop(true);
  EXPECT_TRUE(g.estop_asserted());
  g.set_interlock(false);
  EXPECT_FALSE(g.interlock_closed());
  g.set_ready(true);
  EXPECT_TRUE(g.ready());
}
