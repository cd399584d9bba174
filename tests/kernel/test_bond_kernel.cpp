#include <gtest/gtest.h>
#include "bpm_bond_kernel.h"
TEST(Placeholder, Builds) { EXPECT_EQ(BPM::HISTORY_SIZE, 14); }
