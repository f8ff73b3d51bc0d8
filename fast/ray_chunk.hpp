// What phase A of a ray's render pass hands phases B and C (docs/fast.md, "Data layout and the
// frame"): events in ray order, and per object a slot of structure-of-arrays lanes that one
// kernel call classifies; and what the pass gives back for its pixel.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace idvr::fast {

// Kernel work per chunk at most, in samples.
inline constexpr int kMaxChunk = 256;

// What the samples of an event need from the kernel.
enum Need : std::uint8_t { kNeedValue = 1, kNeedClassify = 2, kNeedGradient = 4 };

// The samples of one object in a chunk, structure-of-arrays, classified in one kernel call.
struct Slot {
  int object = -1;
  std::uint8_t needs = 0;
  std::size_t count = 0;
  std::vector<float> pos[3], level, normal[3], value, tf[4], pre[4], transmittance, grad[3];
  std::vector<std::int32_t> hasNormal;

  void allocate(std::size_t lanes) {
    for (auto* v :
         {&pos[0], &pos[1], &pos[2], &level, &normal[0], &normal[1], &normal[2], &value, &tf[0],
          &tf[1], &tf[2], &tf[3], &pre[0], &pre[1], &pre[2], &pre[3], &grad[0], &grad[1], &grad[2]})
      v->assign(lanes, 0.0f);
    transmittance.assign(lanes, 1.0f);
    hasNormal.assign(lanes, 0);
  }
  int push(const glm::dvec3& p, float lvl) {
    const std::size_t lane = count++;
    for (int a = 0; a < 3; ++a) pos[a][lane] = float(p[a]);
    level[lane] = lvl;
    hasNormal[lane] = 0;
    return int(lane);
  }
};
constexpr int kSlots = 4;

struct Event {
  // kEndSegment: ends the pending segment (a cut sample, or one of another object that a screen
  // door or thinning leaves out), and nothing else.
  enum Kind : std::uint8_t { kEndSegment, kEmpty, kSamples };
  Kind kind = kSamples;
  bool plain = false;      // composited alone as DVR (not part of a segment)
  bool occluding = false;  // VPImC: into the occluder accumulator
  std::uint8_t needs = 0;  // 0: contributes nothing (invisible, or skipped)
  int owner = -1;
  double level = 1.0;
  // kSamples: samples k, k+1, ..., k+count-1, in lanes lane.. of slot (slot < 0: none needed).
  // kEmpty: k is the last of a run of samples that add nothing (its depth decides termination),
  // `first` its first: the run's samples from `first` on where the reference tests termination
  // (every one, except that a `single` run is one drawn sample of a screen door or thinning).
  long k = 0, first = 0;
  bool single = false;
  // kSamples of a non-DVR segment that read only +0 voxels (Frame::zeroBlocks): not classified,
  // no slot; each still counts in its segment (x-ray's mean) and gives MIP the value 0.
  bool zero = false;
  int count = 1, lane = 0, slot = -1;
  // Lattice points before this event (since the one before it) or in it that skipping left
  // unclassified: counted when phase C reaches the event, so that points past the sample that
  // ends the ray are never counted, however far ahead phase A walked.
  std::uint32_t skipped = 0;
};

// Whether samples from lattice index k on, of the object and level of `proto`, continue event
// `previous` (its kind, slot and lanes aside): the same segment, the next index.
inline bool continuesEvent(const Event& previous, long k, const Event& proto) {
  return previous.k + previous.count == k && previous.owner == proto.owner &&
         previous.level == proto.level && previous.occluding == proto.occluding;
}
struct PixelResult {
  glm::dvec4 colour{0.0}, occluder{0.0};
  std::uint64_t classified = 0, skipped = 0;
  bool terminated = false;
  std::uint64_t afterTermination = 0;  // the ray's samples after the one that ended it
};

}  // namespace idvr::fast
