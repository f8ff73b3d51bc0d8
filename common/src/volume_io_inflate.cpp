// Counting what a compressed payload inflates to, for the readers' size checks
// (volume_io_detail.hpp).
#include <algorithm>
#include <string>
#include <vector>

#include <zlib.h>

#include "volume_io_detail.hpp"

namespace idvr::detail {

std::uint64_t inflatedLength(std::istream& in, std::uint64_t needed, Compressed format,
                             std::string& cause) {
  const bool members = format == Compressed::GzipMembers;
  z_stream z{};
  // 16 + MAX_WBITS: gzip only; 32 + MAX_WBITS: zlib or gzip, detected from the header.
  if (inflateInit2(&z, (members ? 16 : 32) + MAX_WBITS) != Z_OK) {
    cause = "zlib could not start";
    return 0;
  }
  std::vector<unsigned char> input(1 << 16), output(1 << 16);
  auto refill = [&] {  // false at the end of the file
    in.read(reinterpret_cast<char*>(input.data()), std::streamsize(input.size()));
    z.next_in = input.data();
    z.avail_in = uInt(in.gcount());
    return z.avail_in != 0;
  };
  std::uint64_t produced = 0;
  while (produced < needed && cause.empty()) {
    if (z.avail_in == 0 && !refill()) break;
    z.next_out = output.data();
    z.avail_out = uInt(output.size());
    const int status = inflate(&z, Z_NO_FLUSH);
    produced += output.size() - z.avail_out;
    if (status == Z_STREAM_END) {
      if (!members) break;
      // Another gzip member may follow (zlib's gzread reads them all); anything else ends it.
      if (z.avail_in == 0) refill();
      if (z.avail_in < 2 || z.next_in[0] != 0x1f || z.next_in[1] != 0x8b) break;
      inflateReset(&z);
    } else if (status == Z_BUF_ERROR && z.avail_in == 0) {
      continue;  // needs more input
    } else if (status != Z_OK) {
      cause = z.msg != nullptr ? z.msg : "zlib error " + std::to_string(status);
    }
  }
  inflateEnd(&z);
  return std::min(produced, needed);
}

bool compressedStreamEnds(std::istream& in, std::string& cause) {
  z_stream z{};
  if (inflateInit2(&z, 32 + MAX_WBITS) != Z_OK) {
    cause = "zlib could not start";
    return false;
  }
  std::vector<unsigned char> input(1 << 16), output(1 << 16);
  bool ended = false;
  while (!ended && cause.empty()) {
    if (z.avail_in == 0) {
      in.read(reinterpret_cast<char*>(input.data()), std::streamsize(input.size()));
      z.next_in = input.data();
      z.avail_in = uInt(in.gcount());
      if (z.avail_in == 0) {
        cause = "the compressed stream ends early";
        break;
      }
    }
    z.next_out = output.data();
    z.avail_out = uInt(output.size());
    const int status = inflate(&z, Z_NO_FLUSH);
    if (status == Z_STREAM_END) {
      ended = true;
    } else if (status != Z_OK && !(status == Z_BUF_ERROR && z.avail_in == 0)) {
      cause = z.msg != nullptr ? z.msg : "zlib error " + std::to_string(status);
    }
  }
  inflateEnd(&z);
  return ended;
}

}  // namespace idvr::detail
