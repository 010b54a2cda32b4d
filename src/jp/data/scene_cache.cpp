#include "jp/data/scene_cache.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <xxhash.h>
#include <zstd.h>

#include "jp/core/dir_lock.h"
#include "jp/core/file_util.h"
#include "jp/core/hash.h"
#include "jp/scene/feature_layout.h"

namespace jp::data {

static_assert(std::endian::native == std::endian::little,
              "the cache format is little-endian; add byte swapping for this platform");

namespace {

constexpr size_t kAlign = 64;
constexpr char kShardMagic[8] = {'J', 'P', 'S', 'C', 'A', 'C', 'H', 'E'};
constexpr char kRecordMagic[4] = {'J', 'P', 'S', 'R'};
// Fast to write and to read (about 1 GB/s decompression per core); levels above 1 save ~2 %.
constexpr int kRecordZstdLevel = 1;
// A record larger than this is corrupt (a real scene's is about 0.2 MB decompressed).
constexpr uint64_t kMaxRecordBytes = uint64_t{1} << 30;

struct ShardHeader {
  char magic[8];
  uint32_t version;
  uint32_t header_bytes;
  uint64_t options_hash;
  uint64_t num_records;
  uint64_t file_bytes;
  uint64_t index_checksum;  // FNV-1a of the index table
  uint8_t reserved[16];
};
static_assert(sizeof(ShardHeader) == 64);

struct RecordHeader {
  char magic[4];
  uint32_t meta_bytes;
  uint64_t record_bytes;  // the record decompressed: this header + meta + sections (its layout)
  int32_t num_actors;
  int32_t num_lanes;
  int32_t history_steps;
  int32_t future_steps;
  int32_t lane_nodes;
  uint32_t has_future;
  uint32_t num_scored;
  uint32_t future_valid;  // (actor, step) pairs of the future that exist (pad_fut != 0)
  uint64_t checksum;  // record_checksum(): XXH3-64 of the header before it and all bytes after it
  uint64_t stored_bytes;  // on disk: this header + the zstd frame of the bytes after it
};
static_assert(sizeof(RecordHeader) == 64);
static_assert(offsetof(RecordHeader, checksum) == 48);

// The checksum of a record: XXH3-64 of every byte but the checksum field itself (the header
// with that field zeroed seeds the hash of the bytes after the header).
uint64_t record_checksum(const uint8_t* record, size_t size) {
  uint8_t header[sizeof(RecordHeader)];
  std::memcpy(header, record, sizeof(header));
  std::memset(header + offsetof(RecordHeader, checksum), 0, sizeof(uint64_t));
  const uint64_t head = XXH3_64bits(header, sizeof(header));
  return XXH3_64bits_withSeed(record + sizeof(header), size - sizeof(header), head);
}

size_t align_up(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

std::string hex(uint64_t value) {
  char buffer[24];
  std::snprintf(buffer, sizeof(buffer), "0x%016llx", static_cast<unsigned long long>(value));
  return buffer;
}

// The array sections of a record, in file order.
enum SectionId {
  kOrig,
  kRot,
  kActorCtrs,
  kActorVecs,
  kLaneCtrs,
  kLaneVecs,
  kActors,
  kLanes,
  kPosFut,
  kAngFut,
  kVelFut,
  kPadFut,
  kTrainMask,
  kYawLossMask,
  kLaneTokenSegment,
  kNumSections,
};

struct Section {
  size_t offset = 0;
  size_t bytes = 0;
};

struct RecordLayout {
  std::array<Section, kNumSections> sections;
  size_t total = 0;
};

RecordLayout record_layout(int64_t na, int64_t nl, int64_t history, int64_t future, int64_t nodes,
                           size_t meta_bytes) {
  using namespace scene;
  const std::array<size_t, kNumSections> bytes = {
      2 * 4,
      4 * 4,
      static_cast<size_t>(na * 2 * 4),
      static_cast<size_t>(na * 2 * 4),
      static_cast<size_t>(nl * 2 * 4),
      static_cast<size_t>(nl * 2 * 4),
      static_cast<size_t>(na * kActorChannels * history * 4),
      static_cast<size_t>(nl * nodes * kLaneChannels * 4),
      static_cast<size_t>(na * future * 2 * 4),
      static_cast<size_t>(na * future * 2 * 4),
      static_cast<size_t>(na * future * 2 * 4),
      static_cast<size_t>(na * future * 2),
      static_cast<size_t>(na),
      static_cast<size_t>(na),
      static_cast<size_t>(nl * 8)};
  RecordLayout layout;
  size_t offset = align_up(sizeof(RecordHeader) + meta_bytes);
  for (int s = 0; s < kNumSections; ++s) {
    layout.sections[s] = {offset, bytes[s]};
    offset = align_up(offset + bytes[s]);
  }
  layout.total = offset;
  return layout;
}

void put_string(std::vector<uint8_t>& out, const std::string& text) {
  const uint32_t size = static_cast<uint32_t>(text.size());
  const size_t at = out.size();
  out.resize(at + 4 + size);
  std::memcpy(&out[at], &size, 4);
  std::memcpy(&out[at + 4], text.data(), size);
}

// Bounds-checked reader over the meta section.
class MetaReader {
 public:
  MetaReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool read_string(std::string* out) {
    uint32_t size = 0;
    if (!read_bytes(&size, 4) || size > size_ - pos_) return false;
    out->assign(reinterpret_cast<const char*>(data_ + pos_), size);
    pos_ += size;
    return true;
  }
  bool read_bytes(void* out, size_t n) {
    if (n > size_ - pos_) return false;
    std::memcpy(out, data_ + pos_, n);
    pos_ += n;
    return true;
  }
  bool at_end() const { return pos_ == size_; }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

template <typename T>
void put_section(std::vector<uint8_t>& out, const Section& section, const T* data, size_t count) {
  JP_CHECK(section.bytes == count * sizeof(T), "cache record: section size mismatch");
  if (count > 0) std::memcpy(&out[section.offset], data, section.bytes);
}

Status write_manifest(const std::filesystem::path& dir, uint64_t options_hash,
                      const std::string& options_text, const std::vector<int64_t>& per_shard,
                      const std::vector<CacheWriter::Skipped>& skipped, int64_t num_scenes) {
  nlohmann::ordered_json manifest;
  manifest["format"] = "jointpred-scene-cache";
  manifest["format_version"] = kCacheFormatVersion;
  manifest["options_hash"] = hex(options_hash);
  manifest["scene_options"] = options_text;
  manifest["num_scenes"] = num_scenes;
  nlohmann::ordered_json shards = nlohmann::ordered_json::array();
  for (size_t shard = 0; shard < per_shard.size(); ++shard) {
    if (per_shard[shard] <= 0) continue;
    shards.push_back({{"file", shard_file_name(static_cast<int64_t>(shard))},
                      {"num_records", per_shard[shard]}});
  }
  manifest["shards"] = shards;
  nlohmann::ordered_json skipped_json = nlohmann::ordered_json::array();
  for (const auto& entry : skipped) {
    skipped_json.push_back({{"scenario_id", entry.scenario_id}, {"reason", entry.reason}});
  }
  manifest["skipped"] = skipped_json;
  return write_file_atomic(dir / kCacheManifestName, manifest.dump(1) + "\n");
}

}  // namespace

uint64_t cache_options_hash(const scene::SceneOptions& options) { return options.hash(); }

std::string shard_file_name(int64_t shard) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "shard_%05lld.jps", static_cast<long long>(shard));
  return buffer;
}

std::vector<uint8_t> encode_cache_record(const scene::SimplScene& s) {
  using namespace scene;
  const int64_t na = s.num_actors, nl = s.num_lanes;
  const int64_t H = s.num_history_steps, F = s.num_future_steps, P = s.lane_nodes;
  const int64_t T = s.num_steps, obs = s.obs_steps;

  std::vector<uint8_t> meta;
  put_string(meta, s.scenario_id);
  put_string(meta, s.city);
  for (const std::string& id : s.track_ids) put_string(meta, id);
  for (int64_t a = 0; a < na; ++a) {
    meta.push_back(static_cast<uint8_t>(s.buckets[a]));
    meta.push_back(static_cast<uint8_t>(s.categories[a]));
    meta.push_back(static_cast<uint8_t>(s.object_types[a]));
  }
  const size_t scored_at = meta.size();
  meta.resize(scored_at + 8 * s.scored_actor_indices.size());
  if (!s.scored_actor_indices.empty()) {
    std::memcpy(&meta[scored_at], s.scored_actor_indices.data(), 8 * s.scored_actor_indices.size());
  }

  const RecordLayout layout = record_layout(na, nl, H, F, P, meta.size());
  std::vector<uint8_t> out(layout.total, 0);
  RecordHeader header{};
  std::memcpy(header.magic, kRecordMagic, 4);
  header.meta_bytes = static_cast<uint32_t>(meta.size());
  header.record_bytes = layout.total;
  header.num_actors = static_cast<int32_t>(na);
  header.num_lanes = static_cast<int32_t>(nl);
  header.history_steps = static_cast<int32_t>(H);
  header.future_steps = static_cast<int32_t>(F);
  header.lane_nodes = static_cast<int32_t>(P);
  header.has_future = s.has_future ? 1 : 0;
  header.num_scored = static_cast<uint32_t>(s.scored_actor_indices.size());
  uint64_t future_valid = 0;
  for (int64_t a = 0; a < na; ++a) {
    for (int64_t t = obs; t < T; ++t) future_valid += s.has_flags[a * T + t] != 0;
  }
  header.future_valid = static_cast<uint32_t>(future_valid);
  if (!meta.empty()) std::memcpy(out.data() + sizeof(header), meta.data(), meta.size());

  const auto& sec = layout.sections;
  put_section(out, sec[kOrig], s.orig_W.data(), 2);
  put_section(out, sec[kRot], s.rot_W.data(), 4);
  put_section(out, sec[kActorCtrs], s.actor_ctrs_S.data(), s.actor_ctrs_S.size());
  put_section(out, sec[kActorVecs], s.actor_vecs_S.data(), s.actor_vecs_S.size());
  put_section(out, sec[kLaneCtrs], s.lane_ctrs_S.data(), s.lane_ctrs_S.size());
  put_section(out, sec[kLaneVecs], s.lane_vecs_S.data(), s.lane_vecs_S.size());
  put_section(out, sec[kActors], s.actor_features.data(), s.actor_features.size());
  put_section(out, sec[kLanes], s.lane_features.data(), s.lane_features.size());
  // Future steps [obs, T) of the [N_a, T, C] arrays.
  const auto put_future = [&](const Section& section, const auto* src, int64_t channels) {
    using T_elem = std::remove_cv_t<std::remove_pointer_t<decltype(src)>>;
    const size_t row = static_cast<size_t>(F * channels) * sizeof(T_elem);
    JP_CHECK(section.bytes == row * na, "cache record: future section size");
    for (int64_t a = 0; a < na && row > 0; ++a) {
      std::memcpy(&out[section.offset + a * row], src + (a * T + obs) * channels, row);
    }
  };
  put_future(sec[kPosFut], s.pos_A.data(), 2);
  put_future(sec[kAngFut], s.ang_cs_A.data(), 2);
  put_future(sec[kVelFut], s.vel_A.data(), 2);
  put_future(sec[kPadFut], s.has_flags.data(), 1);
  put_section(out, sec[kTrainMask], s.train_mask.data(), s.train_mask.size());
  put_section(out, sec[kYawLossMask], s.yaw_loss_mask.data(), s.yaw_loss_mask.size());
  put_section(out, sec[kLaneTokenSegment], s.lane_token_segment.data(),
              s.lane_token_segment.size());
  // Stored: the header, then one zstd frame of every byte after it (the record's layout as
  // decode sees it once decompressed); the checksum over the stored bytes, header included.
  const size_t payload = out.size() - sizeof(RecordHeader);
  std::vector<uint8_t> stored(sizeof(RecordHeader) + ZSTD_compressBound(payload));
  const size_t packed = ZSTD_compress(stored.data() + sizeof(RecordHeader),
                                      stored.size() - sizeof(RecordHeader),
                                      out.data() + sizeof(RecordHeader), payload,
                                      kRecordZstdLevel);
  JP_CHECK(!ZSTD_isError(packed), "cache record: zstd: ", ZSTD_getErrorName(packed));
  stored.resize(sizeof(RecordHeader) + packed);
  header.stored_bytes = stored.size();
  std::memcpy(stored.data(), &header, sizeof(header));
  header.checksum = record_checksum(stored.data(), stored.size());
  std::memcpy(stored.data(), &header, sizeof(header));
  return stored;
}

namespace {

// A tensor of `sizes` (contiguous) at byte `offset` of `storage`: one TensorImpl, no copy.
torch::Tensor storage_view(const c10::Storage& storage, size_t offset, torch::Dtype dtype,
                           c10::IntArrayRef sizes) {
  const caffe2::TypeMeta meta = caffe2::TypeMeta::fromScalarType(dtype);
  auto impl = c10::make_intrusive<c10::TensorImpl>(
      c10::Storage(storage), c10::DispatchKeySet(c10::DispatchKey::CPU), meta);
  impl->set_storage_offset(static_cast<int64_t>(offset / meta.itemsize()));
  impl->set_sizes_contiguous(sizes);
  return torch::Tensor(std::move(impl));
}

}  // namespace

bool verify_cache_record(const uint8_t* record, size_t size) {
  if (size < sizeof(RecordHeader)) return false;
  RecordHeader header;
  std::memcpy(&header, record, sizeof(header));
  return header.checksum == record_checksum(record, size);
}

Expected<SceneTensors> decode_cache_record(std::span<const uint8_t> stored, std::string_view what,
                                           int64_t record, bool verify) {
  using namespace scene;
  const auto fail = [&](const std::string& cause) {
    return Error{std::string(what) + ": record " + std::to_string(record) + ": " + cause};
  };
  const uint8_t* stored_data = stored.data();
  const size_t size = stored.size();
  if (size < sizeof(RecordHeader)) return fail("record shorter than its header");
  RecordHeader header;
  std::memcpy(&header, stored_data, sizeof(header));
  if (std::memcmp(header.magic, kRecordMagic, 4) != 0) return fail("bad record magic");
  if (header.stored_bytes != size) {
    return fail("record size " + std::to_string(size) + " disagrees with its header (" +
                std::to_string(header.stored_bytes) + ")");
  }
  const int64_t na = header.num_actors, nl = header.num_lanes, H = header.history_steps;
  const int64_t F = header.future_steps, P = header.lane_nodes;
  if (na < 1 || nl < 0 || H < 1 || F < 0 || P < 1 || na > (1 << 20) || nl > (1 << 20) || H > 1000 ||
      F > 1000 || P > 1000 || header.num_scored > static_cast<uint32_t>(na) ||
      header.record_bytes > kMaxRecordBytes || header.meta_bytes > header.record_bytes) {
    return fail("implausible record dimensions");
  }
  const RecordLayout layout = record_layout(na, nl, H, F, P, header.meta_bytes);
  if (layout.total != header.record_bytes) return fail("record size disagrees with its dimensions");
  if (verify && header.checksum != record_checksum(stored_data, size)) {
    return fail("checksum mismatch (the record's bytes changed since it was written: a corrupt "
                "disk or copy; re-run `jointpred preprocess`)");
  }
  // One owned buffer holds the decompressed record; every tensor of the scene views it.
  const size_t payload = layout.total - sizeof(RecordHeader);
  const uint8_t* frame = stored_data + sizeof(RecordHeader);
  const size_t frame_bytes = size - sizeof(RecordHeader);
  if (ZSTD_getFrameContentSize(frame, frame_bytes) != payload) {
    return fail("compressed data does not hold the record's " + std::to_string(payload) + " bytes");
  }
  torch::Tensor buffer = torch::empty({static_cast<int64_t>(layout.total)}, torch::kUInt8);
  uint8_t* data = buffer.data_ptr<uint8_t>();
  std::memcpy(data, &header, sizeof(header));
  const size_t unpacked = ZSTD_decompress(data + sizeof(RecordHeader), payload, frame, frame_bytes);
  if (ZSTD_isError(unpacked) || unpacked != payload) {
    return fail(std::string("corrupt compressed data (") +
                (ZSTD_isError(unpacked) ? ZSTD_getErrorName(unpacked) : "short frame") + ")");
  }
  const c10::Storage& bytes = buffer.storage();

  SceneTensors out;
  out.has_future = header.has_future != 0;
  MetaReader meta(data + sizeof(RecordHeader), header.meta_bytes);
  bool ok = meta.read_string(&out.scenario_id) && meta.read_string(&out.city);
  out.track_ids.resize(na);
  for (int64_t a = 0; ok && a < na; ++a) ok = meta.read_string(&out.track_ids[a]);
  out.buckets.resize(na);
  out.categories.resize(na);
  out.object_types.resize(na);
  for (int64_t a = 0; ok && a < na; ++a) {
    uint8_t codes[3];
    ok = meta.read_bytes(codes, 3) && codes[0] <= static_cast<uint8_t>(ActorBucket::kFragment) &&
         codes[1] < av2::kNumTrackCategories && codes[2] < av2::kNumObjectTypes;
    if (!ok) break;
    out.buckets[a] = static_cast<ActorBucket>(codes[0]);
    out.categories[a] = static_cast<av2::TrackCategory>(codes[1]);
    out.object_types[a] = static_cast<av2::ObjectType>(codes[2]);
  }
  out.scored_actor_indices.resize(header.num_scored);
  ok = ok && meta.read_bytes(out.scored_actor_indices.data(), 8 * header.num_scored) &&
       meta.at_end();
  if (!ok) return fail("corrupt record meta data");

  const auto& sec = layout.sections;
  // Views of the (read-only) bytes, sharing the storage that keeps the mapping alive.
  const auto view = [&](SectionId id, std::initializer_list<int64_t> sizes, torch::Dtype dtype) {
    return storage_view(bytes, sec[id].offset, dtype, sizes);
  };
  out.orig = view(kOrig, {2}, torch::kFloat32);
  out.rot = view(kRot, {2, 2}, torch::kFloat32);
  out.actor_ctrs = view(kActorCtrs, {na, 2}, torch::kFloat32);
  out.actor_vecs = view(kActorVecs, {na, 2}, torch::kFloat32);
  out.lane_ctrs = view(kLaneCtrs, {nl, 2}, torch::kFloat32);
  out.lane_vecs = view(kLaneVecs, {nl, 2}, torch::kFloat32);
  out.actors = view(kActors, {na, kActorChannels, H}, torch::kFloat32);
  out.lanes = view(kLanes, {nl, P, kLaneChannels}, torch::kFloat32);
  out.pos_fut = view(kPosFut, {na, F, 2}, torch::kFloat32);
  out.ang_fut = view(kAngFut, {na, F, 2}, torch::kFloat32);
  out.vel_fut = view(kVelFut, {na, F, 2}, torch::kFloat32);
  out.pad_fut = view(kPadFut, {na, F}, torch::kInt16);
  out.train_mask = view(kTrainMask, {na}, torch::kBool);
  out.yaw_loss_mask = view(kYawLossMask, {na}, torch::kBool);
  out.lane_token_segment = view(kLaneTokenSegment, {nl}, torch::kInt64);
  return out;
}

Expected<CacheShard> CacheShard::open(const std::filesystem::path& path,
                                      std::optional<uint64_t> expected_hash) {
  JP_ASSIGN_OR_RETURN(std::shared_ptr<const MappedFile> file, MappedFile::open(path));
  const std::string name = path.string();
  if (file->size() < sizeof(ShardHeader)) {
    return Error{name + ": truncated (" + std::to_string(file->size()) +
                 " bytes, shorter than the 64-byte shard header)"};
  }
  ShardHeader header;
  std::memcpy(&header, file->data(), sizeof(header));
  if (std::memcmp(header.magic, kShardMagic, 8) != 0) {
    return Error{name + ": not a jointpred scene cache shard (bad magic)"};
  }
  if (header.version != kCacheFormatVersion) {
    return Error{name + ": cache format version " + std::to_string(header.version) +
                 ", this build reads version " + std::to_string(kCacheFormatVersion) +
                 " (stale cache: re-run `jointpred preprocess`)"};
  }
  if (expected_hash && header.options_hash != *expected_hash) {
    return Error{name + ": written with scene options hash " + hex(header.options_hash) +
                 ", expected " + hex(*expected_hash) +
                 " (stale cache: re-run `jointpred preprocess` with these options)"};
  }
  if (header.file_bytes != file->size()) {
    return Error{name + (file->size() < header.file_bytes ? ": truncated" : ": trailing bytes") +
                 " (header says " + std::to_string(header.file_bytes) + " bytes, file has " +
                 std::to_string(file->size()) + ")"};
  }
  const uint64_t index_bytes = header.num_records * 16;
  if (header.num_records > (file->size() - sizeof(ShardHeader)) / 16) {
    return Error{name + ": index extends past the end of the file"};
  }
  const uint8_t* index_data = file->data() + sizeof(ShardHeader);
  if (fnv1a(index_data, index_bytes) != header.index_checksum) {
    return Error{name + ": index checksum mismatch (corrupt shard)"};
  }
  CacheShard shard;
  shard.index_.resize(header.num_records);
  for (uint64_t r = 0; r < header.num_records; ++r) {
    uint64_t entry[2];
    std::memcpy(entry, index_data + 16 * r, 16);
    if (entry[0] < sizeof(ShardHeader) + index_bytes || entry[0] > file->size() ||
        entry[1] > file->size() - entry[0]) {
      return Error{name + ": record " + std::to_string(r) + " lies outside the file"};
    }
    shard.index_[r] = {entry[0], entry[1]};
  }
  shard.options_hash_ = header.options_hash;
  shard.name_ = path.string();
  shard.verified_ = std::make_shared<std::vector<std::atomic<uint8_t>>>(header.num_records);
  shard.file_ = std::move(file);
  return shard;
}

int64_t CacheShard::future_valid(int64_t index) const {
  JP_CHECK(index >= 0 && index < num_records(), "CacheShard::future_valid: index ", index,
           " out of range [0, ", num_records(), ")");
  const auto [offset, bytes] = index_[index];
  if (bytes < sizeof(RecordHeader)) return 0;
  RecordHeader header;
  std::memcpy(&header, file_->data() + offset, sizeof(header));
  return header.future_valid;
}

Expected<SceneTensors> CacheShard::record(int64_t index) const {
  JP_CHECK(index >= 0 && index < num_records(), "CacheShard::record: index ", index,
           " out of range [0, ", num_records(), ")");
  const auto [offset, bytes] = index_[index];
  // The checksum is verified on the first read of each record in this process (every epoch
  // after the first reads verified records); a failure is returned every time.
  std::atomic<uint8_t>& verified = (*verified_)[static_cast<size_t>(index)];
  const bool verify = verified.load(std::memory_order_acquire) == 0;
  auto decoded = decode_cache_record({file_->data() + offset, bytes}, name_, index, verify);
  if (decoded && verify) verified.store(1, std::memory_order_release);
  return decoded;
}

Expected<std::unique_ptr<CacheWriter>> CacheWriter::create(const std::filesystem::path& dir,
                                                           const scene::SceneOptions& options,
                                                           int64_t total, int scenes_per_shard) {
  JP_CHECK(total >= 0 && scenes_per_shard > 0, "CacheWriter: bad total or shard size");
  // One writer per cache: a second one is refused before anything is written.
  JP_ASSIGN_OR_RETURN(DirLock lock, DirLock::acquire(dir, "scene cache"));
  std::error_code ec;
  std::filesystem::remove(dir / kCacheManifestName, ec);
  if (ec)
    return Error{(dir / kCacheManifestName).string() + ": cannot remove (" + ec.message() + ")"};
  std::unique_ptr<CacheWriter> writer(new CacheWriter());
  writer->lock_ = std::move(lock);
  writer->dir_ = dir;
  writer->options_hash_ = cache_options_hash(options);
  writer->options_text_ = options.to_string();
  writer->total_ = total;
  writer->scenes_per_shard_ = scenes_per_shard;
  writer->pending_.resize(total);
  writer->offered_.assign(total, 0);
  const int64_t num_shards = (total + scenes_per_shard - 1) / scenes_per_shard;
  writer->remaining_per_shard_.resize(num_shards);
  for (int64_t shard = 0; shard < num_shards; ++shard) {
    writer->remaining_per_shard_[shard] =
        static_cast<int>(std::min<int64_t>(scenes_per_shard, total - shard * scenes_per_shard));
  }
  writer->records_per_shard_.assign(num_shards, -1);
  return writer;
}

Status CacheWriter::add(int64_t sequence, std::vector<uint8_t> record) {
  return offer(sequence, std::move(record), nullptr);
}

Status CacheWriter::skip(int64_t sequence, std::string scenario_id, std::string reason) {
  const Skipped skipped{std::move(scenario_id), std::move(reason)};
  return offer(sequence, {}, &skipped);
}

Status CacheWriter::offer(int64_t sequence, std::vector<uint8_t> record, const Skipped* skipped) {
  JP_CHECK(sequence >= 0 && sequence < total_, "CacheWriter: sequence ", sequence,
           " out of range [0, ", total_, ")");
  std::vector<std::vector<uint8_t>> shard_records;
  const int64_t shard = sequence / scenes_per_shard_;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    JP_CHECK(!offered_[sequence], "CacheWriter: sequence ", sequence, " offered twice");
    offered_[sequence] = 1;
    if (skipped != nullptr) {
      skipped_.push_back({sequence, *skipped});
    } else {
      pending_[sequence] = std::move(record);
    }
    if (--remaining_per_shard_[shard] > 0) return Status::ok();
    // Last scene of the shard: take its records (in sequence order) and write outside the lock.
    const int64_t begin = shard * scenes_per_shard_;
    const int64_t end = std::min<int64_t>(begin + scenes_per_shard_, total_);
    for (int64_t s = begin; s < end; ++s) {
      if (!pending_[s].empty()) shard_records.push_back(std::move(pending_[s]));
      pending_[s] = {};
    }
  }
  Status status = write_shard(shard, std::move(shard_records));
  if (!status) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (first_error_) first_error_ = status;
  }
  return status;
}

Status CacheWriter::write_shard(int64_t shard, std::vector<std::vector<uint8_t>> records) {
  if (records.empty()) {
    std::lock_guard<std::mutex> lock(mutex_);
    records_per_shard_[shard] = 0;
    return Status::ok();
  }
  const size_t index_bytes = records.size() * 16;
  size_t offset = align_up(sizeof(ShardHeader) + index_bytes);
  std::vector<uint64_t> index(records.size() * 2);
  for (size_t r = 0; r < records.size(); ++r) {
    index[2 * r] = offset;
    index[2 * r + 1] = records[r].size();
    offset = align_up(offset + records[r].size());
  }
  std::vector<uint8_t> bytes(offset, 0);
  ShardHeader header{};
  std::memcpy(header.magic, kShardMagic, 8);
  header.version = kCacheFormatVersion;
  header.header_bytes = sizeof(ShardHeader);
  header.options_hash = options_hash_;
  header.num_records = records.size();
  header.file_bytes = bytes.size();
  std::memcpy(bytes.data() + sizeof(ShardHeader), index.data(), index_bytes);
  header.index_checksum = fnv1a(bytes.data() + sizeof(ShardHeader), index_bytes);
  std::memcpy(bytes.data(), &header, sizeof(header));
  for (size_t r = 0; r < records.size(); ++r) {
    std::memcpy(bytes.data() + index[2 * r], records[r].data(), records[r].size());
    records[r] = {};  // release as we go
  }
  JP_RETURN_IF_ERROR(write_file_atomic(dir_ / shard_file_name(shard), bytes));
  std::lock_guard<std::mutex> lock(mutex_);
  records_per_shard_[shard] = static_cast<int64_t>(index.size() / 2);
  written_ += records_per_shard_[shard];
  return Status::ok();
}

Status CacheWriter::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!first_error_) return first_error_;
  for (int64_t s = 0; s < total_; ++s) {
    if (!offered_[s]) {
      return Status::error(dir_.string() + ": scene " + std::to_string(s) +
                           " was never written or skipped (incomplete cache)");
    }
  }
  std::sort(skipped_.begin(), skipped_.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Skipped> skipped;
  for (const auto& entry : skipped_) skipped.push_back(entry.second);
  return write_manifest(dir_, options_hash_, options_text_, records_per_shard_, skipped, written_);
}

std::vector<CacheWriter::Skipped> CacheWriter::skipped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto sorted = skipped_;
  std::sort(sorted.begin(), sorted.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Skipped> out;
  for (auto& entry : sorted) out.push_back(std::move(entry.second));
  return out;
}

int64_t CacheWriter::num_written() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return written_;
}

}  // namespace jp::data
