// The value bytes of an ODrive SDO (RxSdo / TxSdo, hal/odrive_can.hpp) by
// endpoint type: pure, constexpr, no I/O, no heap, no exceptions.
//
// An endpoint's type comes with its id from the drive firmware's
// flat_endpoints.json ("bool", "uint8", ..., "float"). The value travels
// little-endian in the SDO's four value bytes, a narrower type in the low
// bytes and the rest zero (ODrive's own tools pack it at its natural size).
// 64-bit types do not fit and have no SdoType. docs/can_protocol.md, "SDO".
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string_view>

#include "hal/odrive_can.hpp"

namespace cdpr::odrive {

enum class SdoType : std::uint8_t { kBool, kUint8, kInt8, kUint16, kInt16, kUint32, kInt32, kFloat };

// The flat_endpoints.json type name, or nothing for a type an SDO cannot
// carry (uint64, int64, function, ...).
[[nodiscard]] constexpr std::optional<SdoType> sdo_type(std::string_view name) noexcept {
  if (name == "bool") return SdoType::kBool;
  if (name == "uint8") return SdoType::kUint8;
  if (name == "int8") return SdoType::kInt8;
  if (name == "uint16") return SdoType::kUint16;
  if (name == "int16") return SdoType::kInt16;
  if (name == "uint32") return SdoType::kUint32;
  if (name == "int32") return SdoType::kInt32;
  if (name == "float") return SdoType::kFloat;
  return std::nullopt;
}

[[nodiscard]] constexpr std::string_view sdo_type_name(SdoType t) noexcept {
  switch (t) {
    case SdoType::kBool: return "bool";
    case SdoType::kUint8: return "uint8";
    case SdoType::kInt8: return "int8";
    case SdoType::kUint16: return "uint16";
    case SdoType::kInt16: return "int16";
    case SdoType::kUint32: return "uint32";
    case SdoType::kInt32: return "int32";
    case SdoType::kFloat: return "float";
  }
  return "unknown";
}

// The bytes a value of type t takes in an SDO (its natural size).
[[nodiscard]] constexpr std::uint8_t sdo_type_bytes(SdoType t) noexcept {
  switch (t) {
    case SdoType::kBool:
    case SdoType::kUint8:
    case SdoType::kInt8: return 1;
    case SdoType::kUint16:
    case SdoType::kInt16: return 2;
    case SdoType::kUint32:
    case SdoType::kInt32:
    case SdoType::kFloat: return 4;
  }
  return 4;
}

namespace detail {

[[nodiscard]] constexpr SdoValue sdo_bytes(std::uint32_t v) noexcept {
  return {static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8), static_cast<std::uint8_t>(v >> 16),
          static_cast<std::uint8_t>(v >> 24)};
}

[[nodiscard]] constexpr std::uint32_t sdo_word(const SdoValue& b) noexcept {
  return static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8) |
         (static_cast<std::uint32_t>(b[2]) << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
}

// An integer within [lo, hi] (NaN: no).
[[nodiscard]] constexpr bool whole_in(double v, double lo, double hi) noexcept {
  return v >= lo && v <= hi && static_cast<double>(static_cast<std::int64_t>(v)) == v;
}

}  // namespace detail

// v as an endpoint of type t. False (out untouched) when t cannot hold it:
// a bool other than 0 or 1, an integer type given a fraction or a value
// outside its range, a float given NaN, an infinity or more than the
// largest float. Never wrapped, never rounded to another integer.
[[nodiscard]] constexpr bool sdo_encode(SdoType t, double v, SdoValue& out) noexcept {
  switch (t) {
    case SdoType::kBool:
      if (!(v == 0.0 || v == 1.0)) return false;
      out = detail::sdo_bytes(v == 1.0 ? 1u : 0u);
      return true;
    case SdoType::kUint8:
      if (!detail::whole_in(v, 0.0, 255.0)) return false;
      out = detail::sdo_bytes(static_cast<std::uint32_t>(v));
      return true;
    case SdoType::kInt8:
      if (!detail::whole_in(v, -128.0, 127.0)) return false;
      out = detail::sdo_bytes(static_cast<std::uint8_t>(static_cast<std::int8_t>(v)));
      return true;
    case SdoType::kUint16:
      if (!detail::whole_in(v, 0.0, 65535.0)) return false;
      out = detail::sdo_bytes(static_cast<std::uint32_t>(v));
      return true;
    case SdoType::kInt16:
      if (!detail::whole_in(v, -32768.0, 32767.0)) return false;
      out = detail::sdo_bytes(static_cast<std::uint16_t>(static_cast<std::int16_t>(v)));
      return true;
    case SdoType::kUint32:
      if (!detail::whole_in(v, 0.0, 4294967295.0)) return false;
      out = detail::sdo_bytes(static_cast<std::uint32_t>(v));
      return true;
    case SdoType::kInt32:
      if (!detail::whole_in(v, -2147483648.0, 2147483647.0)) return false;
      out = detail::sdo_bytes(static_cast<std::uint32_t>(static_cast<std::int32_t>(v)));
      return true;
    case SdoType::kFloat: {
      constexpr double kMax = 3.4028234663852886e38;  // FLT_MAX
      if (!(v >= -kMax && v <= kMax)) return false;
      out = detail::sdo_bytes(std::bit_cast<std::uint32_t>(static_cast<float>(v)));
      return true;
    }
  }
  return false;
}

// The value of type t in b. Nothing when the bytes are not a value of t: a
// bool other than 0 or 1, a nonzero byte above the type's width, a float
// that is NaN or infinite.
[[nodiscard]] constexpr std::optional<double> sdo_decode(SdoType t, const SdoValue& b) noexcept {
  const std::uint32_t w = detail::sdo_word(b);
  switch (t) {
    case SdoType::kBool:
      if (w > 1u) return std::nullopt;
      return static_cast<double>(w);
    case SdoType::kUint8:
      if (w > 0xFFu) return std::nullopt;
      return static_cast<double>(w);
    case SdoType::kInt8:
      if (w > 0xFFu) return std::nullopt;
      return static_cast<double>(static_cast<std::int8_t>(static_cast<std::uint8_t>(w)));
    case SdoType::kUint16:
      if (w > 0xFFFFu) return std::nullopt;
      return static_cast<double>(w);
    case SdoType::kInt16:
      if (w > 0xFFFFu) return std::nullopt;
      return static_cast<double>(static_cast<std::int16_t>(static_cast<std::uint16_t>(w)));
    case SdoType::kUint32: return static_cast<double>(w);
    case SdoType::kInt32: return static_cast<double>(static_cast<std::int32_t>(w));
    case SdoType::kFloat: {
      if (!detail::finite_bits(w)) return std::nullopt;
      return static_cast<double>(std::bit_cast<float>(w));
    }
  }
  return std::nullopt;
}

}  // namespace cdpr::odrive
