// lzf.cpp: LZF compression (the liblzf stream format used by PCD binary_compressed).
// Stream: a control byte c < 32 starts a literal run of c + 1 bytes; otherwise a back
// reference of length (c >> 5) + 2 (length 7: plus the next byte) at distance
// ((c & 31) << 8 | next byte) + 1.
#include <cstring>

#include "io/formats.hpp"

namespace simfilter::io {

namespace {
constexpr std::size_t kMaxOff = 1u << 13;     // distances up to 8192
constexpr std::size_t kMaxRef = 7 + 255 + 2;  // longest back reference
constexpr unsigned kHashLog = 14;

inline std::uint32_t hash3(const std::uint8_t* p) {
  const std::uint32_t v = (std::uint32_t(p[0]) << 16) | (std::uint32_t(p[1]) << 8) | p[2];
  return (v * 2654435761u) >> (32 - kHashLog);
}

void flush_literals(std::vector<std::uint8_t>& out, const std::uint8_t* p, std::size_t n) {
  while (n > 0) {
    const std::size_t k = n < 32 ? n : 32;
    out.push_back(static_cast<std::uint8_t>(k - 1));
    out.insert(out.end(), p, p + k);
    p += k;
    n -= k;
  }
}
}  // namespace

std::vector<std::uint8_t> lzf_compress(const std::uint8_t* in, std::size_t n) {
  std::vector<std::uint8_t> out;
  out.reserve(n / 2 + 64);
  std::vector<std::size_t> table(std::size_t(1) << kHashLog, static_cast<std::size_t>(-1));
  std::size_t i = 0, lit = 0;
  while (i + 2 < n) {
    const std::uint32_t h = hash3(in + i);
    const std::size_t ref = table[h];
    table[h] = i;
    if (ref != static_cast<std::size_t>(-1) && ref < i && i - ref - 1 < kMaxOff &&
        std::memcmp(in + ref, in + i, 3) == 0) {
      std::size_t len = 3;
      const std::size_t maxlen = (n - i) < kMaxRef ? (n - i) : kMaxRef;
      while (len < maxlen && in[ref + len] == in[i + len]) ++len;
      flush_literals(out, in + lit, i - lit);
      const std::size_t off = i - ref - 1;
      const std::size_t l = len - 2;
      if (l < 7) {
        out.push_back(static_cast<std::uint8_t>((l << 5) | (off >> 8)));
      } else {
        out.push_back(static_cast<std::uint8_t>((7u << 5) | (off >> 8)));
        out.push_back(static_cast<std::uint8_t>(l - 7));
      }
      out.push_back(static_cast<std::uint8_t>(off & 0xff));
      // Index the positions inside the match so later data can refer to them.
      for (std::size_t k = i + 1; k + 2 < n && k < i + len; ++k) table[hash3(in + k)] = k;
      i += len;
      lit = i;
    } else {
      ++i;
    }
  }
  flush_literals(out, in + lit, n - lit);
  return out;
}

bool lzf_decompress(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t out_size,
                    std::string* why) {
  std::size_t ip = 0, op = 0;
  auto bad = [&](const std::string& w) {
    if (why) *why = w + " at compressed byte " + std::to_string(ip);
    return false;
  };
  while (ip < n) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const std::size_t len = ctrl + 1;
      if (ip + len > n) return bad("literal run past the end of the compressed data");
      if (op + len > out_size) return bad("output larger than the declared size");
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= n) return bad("truncated back reference");
        len += in[ip++];
      }
      if (ip >= n) return bad("truncated back reference");
      const std::size_t off = ((ctrl & 0x1fu) << 8) + in[ip++] + 1;
      len += 2;
      if (off > op) return bad("back reference before the start of the output");
      if (op + len > out_size) return bad("output larger than the declared size");
      const std::size_t ref = op - off;
      for (std::size_t k = 0; k < len; ++k) out[op + k] = out[ref + k];  // may overlap
      op += len;
    }
  }
  if (op != out_size) {
    if (why)
      *why =
          "decompressed " + std::to_string(op) + " bytes, header says " + std::to_string(out_size);
    return false;
  }
  return true;
}

}  // namespace simfilter::io
