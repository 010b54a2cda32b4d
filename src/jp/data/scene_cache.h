// The on-disk preprocessing cache: SIMPL scenes (the SceneTensors fields) in sharded, versioned,
// memory-mapped binary files.
//
// Why sharded + mmap, not one file per scenario: AV2 train has ~200k scenarios; one file each
// costs an open/read/close per sample (~10-30 us of syscalls) and 200k inodes. A shard holds up
// to `scenes_per_shard` consecutive scenarios; the dataset maps every shard once at open, and
// get(i) decompresses the record's one zstd frame into one owned buffer that all of the scene's
// tensors view (no parse beyond a few strings). Shards are written whole with
// jp::write_file_atomic, so a reader never sees a partial shard; the manifest is written last, so
// an interrupted run never looks like a complete cache.
//
// Why no RPE and why compressed: the [5, N, N] RPE was 73 % of a real scene's record (436 KB of
// ~600 KB; AV2's ~200,000 training scenarios would need ~87 GB). It is a pure function of the
// stored token centres and headings, so collate computes it (as the reference's collate_fn does;
// ~10-20 us per real scene, bit-identical to the stored one). What remains (~160 KB per real
// scene: one-hot channels, zero padding) compresses about 3x with zstd level 1, to ~55 KB.
//
// Layout (all integers little-endian):
//   <dir>/manifest.json       format, format_version, options_hash (hex), scene_options (text),
//                             num_scenes, shards [{file, num_records}], skipped [{scenario_id,
//                             reason}]
//   <dir>/shard_NNNNN.jps     ShardHeader (64 B) | index: num_records x {u64 offset, u64 bytes}
//                             | records
//   stored record             RecordHeader (64 B) | one zstd frame of the record after its header
//   record (decompressed, every section 64-byte aligned)
//                             RecordHeader (64 B) | meta (ids, categories, scored indices)
//                             | f32 orig[2] rot[4] actor_ctrs[Na,2] actor_vecs[Na,2]
//                               lane_ctrs[Nl,2] lane_vecs[Nl,2] actors[Na,14,H] lanes[Nl,P,16]
//                               pos_fut[Na,F,2] ang_fut[Na,F,2] vel_fut[Na,F,2]
//                             | i16 pad_fut[Na,F] | u8 train_mask[Na] yaw_loss_mask[Na]
//                             | i64 lane_token_segment[Nl]
// Every record header holds an XXH3-64 checksum of the stored record (header fields and the
// compressed bytes), verified the first time a process reads the record: a flipped bit anywhere
// in a record is an error naming the shard and the record, never silently wrong numbers.
// A writer holds DirLock on the cache folder: a second concurrent writer is refused.
// A reader rejects: another magic, another format version or options hash (stale cache, with a
// message saying so), a file shorter than its header says (truncated), an index or record that
// points outside the file, a record whose sizes disagree with its dimensions or whose compressed
// bytes do not decompress to exactly those sizes.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/dir_lock.h"
#include "jp/core/status.h"
#include "jp/data/mapped_file.h"
#include "jp/data/scene_tensors.h"
#include "jp/scene/scene_options.h"
#include "jp/scene/simpl_scene.h"

namespace jp::data {

// 2: every record carries an XXH3-64 checksum, verified on its first read.
// 3: no RPE (collate computes it, as the reference's collate does); records zstd-compressed.
inline constexpr uint32_t kCacheFormatVersion = 3;
inline constexpr char kCacheManifestName[] = "manifest.json";

// The cache key of the scene options: SceneOptions::hash() (every field that changes the data).
uint64_t cache_options_hash(const scene::SceneOptions& options);

// One scene as a cache record (self-contained bytes, see the layout above).
std::vector<uint8_t> encode_cache_record(const scene::SimplScene& scene);

// A mapped, validated shard file.
class CacheShard {
 public:
  // Validates magic, version, options hash, file size and the index. `expected_hash` nullopt
  // accepts any hash.
  static Expected<CacheShard> open(const std::filesystem::path& path,
                                   std::optional<uint64_t> expected_hash);
  int64_t num_records() const { return static_cast<int64_t>(index_.size()); }
  uint64_t options_hash() const { return options_hash_; }
  const std::filesystem::path& path() const { return file_->path(); }
  // The record as tensors over one freshly decompressed buffer (the scene owns it). Errors name
  // the file and the record. Thread-safe.
  Expected<SceneTensors> record(int64_t index) const;
  // How many (actor, future step) pairs of the record exist, from its header alone (no
  // decompression, no checksum: record() checks the record when it is read).
  int64_t future_valid(int64_t index) const;

 private:
  std::shared_ptr<const MappedFile> file_;
  std::string name_;      // file name for errors
  std::vector<std::pair<uint64_t, uint64_t>> index_;  // (offset, bytes)
  uint64_t options_hash_ = 0;
  // Per record: checksum verified in this process (shared by copies of the shard).
  std::shared_ptr<std::vector<std::atomic<uint8_t>>> verified_;
};

// Decodes one stored record (header + zstd frame, as CacheShard's index points at it) into
// tensors that view one owned buffer. Errors are prefixed with `what` (e.g. "shard_00003.jps")
// and the record number. `verify` checks the record's checksum first.
Expected<SceneTensors> decode_cache_record(std::span<const uint8_t> stored, std::string_view what,
                                           int64_t record = 0, bool verify = true);
// True when the record's checksum matches its bytes (benchmarks measure this cost alone).
bool verify_cache_record(const uint8_t* record, size_t size);

// Writes a cache from scenes offered in any order by any number of threads. The scenes are
// numbered 0..total-1 (e.g. the discovered scenario order); shard k holds the successful ones of
// [k * scenes_per_shard, (k + 1) * scenes_per_shard) in that order, written as soon as all of
// them have been offered.
class CacheWriter {
 public:
  struct Skipped {
    std::string scenario_id;
    std::string reason;
  };

  // Creates `dir` and removes a previous manifest (the cache is incomplete until finish()).
  static Expected<std::unique_ptr<CacheWriter>> create(const std::filesystem::path& dir,
                                                       const scene::SceneOptions& options,
                                                       int64_t total, int scenes_per_shard = 256);
  // Thread-safe; exactly one add() or skip() per sequence number. A shard write error is returned
  // by the call that completed the shard (and again by finish()).
  Status add(int64_t sequence, std::vector<uint8_t> record);
  Status skip(int64_t sequence, std::string scenario_id, std::string reason);
  // Writes the manifest. Fails if a sequence number was never offered or a shard failed.
  Status finish();

  int64_t num_written() const;
  // The skipped scenes in sequence order (complete after finish()).
  std::vector<Skipped> skipped() const;

 private:
  CacheWriter() = default;
  Status offer(int64_t sequence, std::vector<uint8_t> record, const Skipped* skipped);
  Status write_shard(int64_t shard, std::vector<std::vector<uint8_t>> records);

  DirLock lock_;  // held until the writer is destroyed
  std::filesystem::path dir_;
  uint64_t options_hash_ = 0;
  std::string options_text_;
  int64_t total_ = 0;
  int scenes_per_shard_ = 256;
  mutable std::mutex mutex_;
  std::vector<std::vector<uint8_t>> pending_;  // [total] records not yet written
  std::vector<uint8_t> offered_;               // [total]
  std::vector<int> remaining_per_shard_;
  std::vector<int64_t> records_per_shard_;            // -1 until written
  std::vector<std::pair<int64_t, Skipped>> skipped_;  // (sequence, scene)
  Status first_error_;
  int64_t written_ = 0;
};

std::string shard_file_name(int64_t shard);

}  // namespace jp::data
