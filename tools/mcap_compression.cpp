// Chunk compression: zstd and lz4 frames, decompressed with the output growing only as real
// output arrives.
#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <memory>

#include "mcap_records.hpp"

namespace ugvreg::mcap {

namespace {

// Grows `out` only as real output arrives (never beyond `expected`).
void grow(std::string& out, std::size_t used, std::size_t expected) {
  const std::size_t next =
      std::min<std::size_t>(expected, std::max<std::size_t>(2 * out.size(), 1u << 16));
  out.resize(std::max(next, used));
}

}  // namespace

namespace detail {

std::string decompress(std::string_view in, const std::string& compression, std::uint64_t expected,
                       const Cursor& where) {
  std::string out;
  const std::size_t want = static_cast<std::size_t>(expected);
  out.resize(std::min<std::size_t>(want, std::max<std::size_t>(in.size() * 4, 1u << 16)));
  std::size_t used = 0;
  if (compression == "zstd") {
    std::unique_ptr<ZSTD_DStream, decltype(&ZSTD_freeDStream)> ds(ZSTD_createDStream(),
                                                                  ZSTD_freeDStream);
    if (!ds) where.fail("zstd: out of memory");
    ZSTD_inBuffer input{in.data(), in.size(), 0};
    std::size_t last = 1;
    while (input.pos < input.size || last != 0) {
      if (used == out.size()) {
        if (used == want)
          where.fail("zstd data decompresses to more than the chunk's uncompressed_size " +
                     std::to_string(expected));
        grow(out, used, want);
      }
      ZSTD_outBuffer output{out.data() + used, out.size() - used, 0};
      const std::size_t before_in = input.pos;
      last = ZSTD_decompressStream(ds.get(), &output, &input);
      if (ZSTD_isError(last))
        where.fail(std::string("corrupt zstd data: ") + ZSTD_getErrorName(last));
      used += output.pos;
      if (output.pos == 0 && input.pos == before_in && output.size > 0)
        where.fail("zstd data ends in the middle of a frame (truncated chunk)");
    }
  } else if (compression == "lz4") {
    LZ4F_dctx* raw = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)))
      where.fail("lz4: out of memory");
    std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> dctx(
        raw, LZ4F_freeDecompressionContext);
    std::size_t pos = 0, hint = 1;
    while (pos < in.size() || hint != 0) {
      if (used == out.size()) {
        if (used == want)
          where.fail("lz4 data decompresses to more than the chunk's uncompressed_size " +
                     std::to_string(expected));
        grow(out, used, want);
      }
      std::size_t out_size = out.size() - used, in_size = in.size() - pos;
      hint = LZ4F_decompress(dctx.get(), out.data() + used, &out_size, in.data() + pos, &in_size,
                             nullptr);
      if (LZ4F_isError(hint))
        where.fail(std::string("corrupt lz4 data: ") + LZ4F_getErrorName(hint));
      used += out_size;
      pos += in_size;
      if (out_size == 0 && in_size == 0 && hint != 0)
        where.fail("lz4 data ends in the middle of a frame (truncated chunk)");
    }
  } else {
    where.fail("unknown compression '" + compression +
               "' (this reader knows '', 'zstd' and 'lz4')");
  }
  if (used != want)
    where.fail("decompresses to " + std::to_string(used) +
               " bytes, the chunk's uncompressed_size says " + std::to_string(expected));
  out.resize(used);
  return out;
}

std::string compress(const std::string& in, Compression c) {
  if (c == Compression::kZstd) {
    std::string out(ZSTD_compressBound(in.size()), '\0');
    const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
    if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
    out.resize(n);
    return out;
  }
  if (c == Compression::kLz4) {
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = in.size();
    std::string out(LZ4F_compressFrameBound(in.size(), &prefs), '\0');
    const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), &prefs);
    if (LZ4F_isError(n)) throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(n));
    out.resize(n);
    return out;
  }
  return in;
}

}  // namespace detail

const char* compression_name(Compression c) {
  switch (c) {
    case Compression::kZstd:
      return "zstd";
    case Compression::kLz4:
      return "lz4";
    default:
      return "";
  }
}

std::optional<Compression> parse_compression(std::string_view name) {
  if (name.empty() || name == "none") return Compression::kNone;
  if (name == "zstd") return Compression::kZstd;
  if (name == "lz4") return Compression::kLz4;
  return std::nullopt;
}

}  // namespace ugvreg::mcap
