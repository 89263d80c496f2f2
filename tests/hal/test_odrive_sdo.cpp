// SDO values by endpoint type (hal/odrive_sdo.hpp): byte-exact packing
// against hand-written bytes, every refusal, and the round trip of every
// type through an RxSdo frame and back.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "hal/odrive_sdo.hpp"

namespace cdpr::odrive {
namespace {

SdoValue packed(SdoType t, double v) {
  SdoValue out{0xEE, 0xEE, 0xEE, 0xEE};
  EXPECT_TRUE(sdo_encode(t, v, out)) << sdo_type_name(t) << " " << v;
  return out;
}

TEST(OdriveSdo, TypeNamesOfFlatEndpointsMapToTheTypesAnSdoCarries) {
  EXPECT_EQ(sdo_type("bool"), SdoType::kBool);
  EXPECT_EQ(sdo_type("uint8"), SdoType::kUint8);
  EXPECT_EQ(sdo_type("int8"), SdoType::kInt8);
  EXPECT_EQ(sdo_type("uint16"), SdoType::kUint16);
  EXPECT_EQ(sdo_type("int16"), SdoType::kInt16);
  EXPECT_EQ(sdo_type("uint32"), SdoType::kUint32);
  EXPECT_EQ(sdo_type("int32"), SdoType::kInt32);
  EXPECT_EQ(sdo_type("float"), SdoType::kFloat);
  for (const char* n : {"uint64", "int64", "function", "endpoint_ref", "Float", ""})
    EXPECT_FALSE(sdo_type(n).has_value()) << n;
  for (SdoType t : {SdoType::kBool, SdoType::kUint8, SdoType::kInt8, SdoType::kUint16, SdoType::kInt16,
                    SdoType::kUint32, SdoType::kInt32, SdoType::kFloat})
    EXPECT_EQ(sdo_type(sdo_type_name(t)), t);
}

TEST(OdriveSdo, ValuesAreLittleEndianInTheLowBytesTheRestZero) {
  EXPECT_EQ(packed(SdoType::kBool, 1.0), (SdoValue{0x01, 0x00, 0x00, 0x00}));
  EXPECT_EQ(packed(SdoType::kUint8, 200.0), (SdoValue{0xC8, 0x00, 0x00, 0x00}));
  EXPECT_EQ(packed(SdoType::kInt8, -2.0), (SdoValue{0xFE, 0x00, 0x00, 0x00}));
  EXPECT_EQ(packed(SdoType::kUint16, 1000.0), (SdoValue{0xE8, 0x03, 0x00, 0x00}));
  EXPECT_EQ(packed(SdoType::kInt16, -1000.0), (SdoValue{0x18, 0xFC, 0x00, 0x00}));
  EXPECT_EQ(packed(SdoType::kUint32, 1000000.0), (SdoValue{0x40, 0x42, 0x0F, 0x00}));
  EXPECT_EQ(packed(SdoType::kInt32, -1.0), (SdoValue{0xFF, 0xFF, 0xFF, 0xFF}));
  // 1.5f = 0x3FC00000; 0.1667 rounds to the nearest float, 0x3E2AB368.
  EXPECT_EQ(packed(SdoType::kFloat, 1.5), (SdoValue{0x00, 0x00, 0xC0, 0x3F}));
  EXPECT_EQ(packed(SdoType::kFloat, 0.1667), (SdoValue{0x68, 0xB3, 0x2A, 0x3E}));
}

TEST(OdriveSdo, AValueTheTypeCannotHoldIsRefusedNeverWrappedOrRounded) {
  const SdoValue before{1, 2, 3, 4};
  struct Case {
    SdoType t;
    double v;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (const Case c :
       {Case{SdoType::kBool, 2.0}, Case{SdoType::kBool, 0.5}, Case{SdoType::kBool, nan}, Case{SdoType::kUint8, 256.0},
        Case{SdoType::kUint8, -1.0}, Case{SdoType::kUint8, 1.5}, Case{SdoType::kInt8, 128.0},
        Case{SdoType::kInt8, -129.0}, Case{SdoType::kUint16, 65536.0}, Case{SdoType::kInt16, 32768.0},
        Case{SdoType::kUint32, 4294967296.0}, Case{SdoType::kUint32, -1.0}, Case{SdoType::kInt32, 2147483648.0},
        Case{SdoType::kInt32, 0.25}, Case{SdoType::kInt32, nan}, Case{SdoType::kFloat, nan}, Case{SdoType::kFloat, inf},
        Case{SdoType::kFloat, -inf}, Case{SdoType::kFloat, 1e39}}) {
    SdoValue out = before;
    EXPECT_FALSE(sdo_encode(c.t, c.v, out)) << sdo_type_name(c.t) << " " << c.v;
    EXPECT_EQ(out, before);
  }
  // The ends of each range are accepted.
  SdoValue out{};
  EXPECT_TRUE(sdo_encode(SdoType::kInt8, -128.0, out));
  EXPECT_TRUE(sdo_encode(SdoType::kUint32, 4294967295.0, out));
  EXPECT_TRUE(sdo_encode(SdoType::kInt32, -2147483648.0, out));
  EXPECT_TRUE(sdo_encode(SdoType::kFloat, -3.4028234663852886e38, out));
}

TEST(OdriveSdo, BytesThatAreNotAValueOfTheTypeDecodeToNothing) {
  EXPECT_FALSE(sdo_decode(SdoType::kBool, SdoValue{0x02, 0, 0, 0}).has_value());
  EXPECT_FALSE(sdo_decode(SdoType::kUint8, SdoValue{0x01, 0x01, 0, 0}).has_value());  // a wider value
  EXPECT_FALSE(sdo_decode(SdoType::kInt16, SdoValue{0x00, 0x00, 0x01, 0}).has_value());
  EXPECT_FALSE(sdo_decode(SdoType::kFloat, SdoValue{0x00, 0x00, 0xC0, 0x7F}).has_value());  // NaN
  EXPECT_FALSE(sdo_decode(SdoType::kFloat, SdoValue{0x00, 0x00, 0x80, 0xFF}).has_value());  // -inf
  EXPECT_EQ(sdo_decode(SdoType::kInt8, SdoValue{0xFE, 0, 0, 0}), -2.0);
  EXPECT_EQ(sdo_decode(SdoType::kInt16, SdoValue{0x18, 0xFC, 0, 0}), -1000.0);
  EXPECT_EQ(sdo_decode(SdoType::kInt32, SdoValue{0xFF, 0xFF, 0xFF, 0xFF}), -1.0);
  EXPECT_EQ(sdo_decode(SdoType::kUint32, SdoValue{0xFF, 0xFF, 0xFF, 0xFF}), 4294967295.0);
  EXPECT_EQ(sdo_decode(SdoType::kFloat, SdoValue{0x00, 0x00, 0xC0, 0x3F}), 1.5);
}

TEST(OdriveSdo, EveryTypeSurvivesAWriteFrameAndItsReadBack) {
  struct Case {
    SdoType t;
    double v;
  };
  for (const Case c :
       {Case{SdoType::kBool, 1.0}, Case{SdoType::kBool, 0.0}, Case{SdoType::kUint8, 63.0}, Case{SdoType::kInt8, -128.0},
        Case{SdoType::kUint16, 65535.0}, Case{SdoType::kInt16, -32768.0}, Case{SdoType::kUint32, 1.0},
        Case{SdoType::kInt32, -2147483648.0}, Case{SdoType::kFloat, 0.25}, Case{SdoType::kFloat, -30.0}}) {
    RxSdo w{SdoOpcode::kWrite, 291, {}};
    ASSERT_TRUE(sdo_encode(c.t, c.v, w.value));
    RxSdo got;
    ASSERT_EQ(decode(encode(5, w), got), DecodeStatus::kOk);
    // The drive echoes the value in its TxSdo.
    TxSdo echo;
    ASSERT_EQ(decode(encode(5, TxSdo{got.endpoint_id, got.value}), echo), DecodeStatus::kOk);
    EXPECT_EQ(echo.endpoint_id, 291);
    EXPECT_EQ(sdo_decode(c.t, echo.value), c.v) << sdo_type_name(c.t);
  }
}

static_assert(sdo_type("float") == SdoType::kFloat);

TEST(OdriveSdo, EachTypeTakesItsNaturalSizeInTheValueBytes) {
  EXPECT_EQ(sdo_type_bytes(SdoType::kBool), 1);
  EXPECT_EQ(sdo_type_bytes(SdoType::kUint8), 1);
  EXPECT_EQ(sdo_type_bytes(SdoType::kInt8), 1);
  EXPECT_EQ(sdo_type_bytes(SdoType::kUint16), 2);
  EXPECT_EQ(sdo_type_bytes(SdoType::kInt16), 2);
  EXPECT_EQ(sdo_type_bytes(SdoType::kUint32), 4);
  EXPECT_EQ(sdo_type_bytes(SdoType::kInt32), 4);
  EXPECT_EQ(sdo_type_bytes(SdoType::kFloat), 4);
}

}  // namespace
}  // namespace cdpr::odrive
