// The SIMPL feature layouts in one place (architecture.md §2.6, simpl-spec.md §1.10, §1.8):
// the per-step actor channels, the per-node lane channels, the RPE channels and the one-hot
// vocabularies, by name and offset. Model input widths derive from these constants.
#pragma once

namespace jp::scene {

// ---- Time axis (simpl-spec.md §1.1) ----
inline constexpr int kDefaultObsSteps = 50;   // history steps 0..49, 49 = "now"
inline constexpr int kDefaultPredSteps = 60;  // future steps 50..109
// The collate drops history steps 0 and 1 (quirk 8A.1, `actors[..., 2:]`): the model sees 48.
inline constexpr int kActorFirstStep = 2;
inline constexpr int kDefaultActorSteps = kDefaultObsSteps - kActorFirstStep;  // 48

// ---- Actor object-type one-hot (§1.3), SIMPL order ----
inline constexpr int kActorTypeVehicle = 0;
inline constexpr int kActorTypePedestrian = 1;
inline constexpr int kActorTypeMotorcyclist = 2;
inline constexpr int kActorTypeCyclist = 3;
inline constexpr int kActorTypeBus = 4;
inline constexpr int kActorTypeUnknown = 5;
inline constexpr int kActorTypeOther = 6;  // static, background, construction, riderless bicycle
inline constexpr int kNumActorTypes = 7;

// ---- Actor input channels, per history step: ACTORS [N_a, kActorChannels, steps] (§1.10) ----
inline constexpr int kActorDx = 0;  // local displacement pos[t] - pos[t-1] (0 at t = 0), m
inline constexpr int kActorDy = 1;
inline constexpr int kActorCos = 2;  // cos of the local heading
inline constexpr int kActorSin = 3;  // sin of the local heading
inline constexpr int kActorVx = 4;   // local velocity, m/s (0 at unobserved steps)
inline constexpr int kActorVy = 5;
inline constexpr int kActorType = 6;  // kNumActorTypes one-hot channels, 0 at unobserved steps
inline constexpr int kActorHas = kActorType + kNumActorTypes;  // 13: 1 at observed steps
inline constexpr int kActorChannels = kActorHas + 1;           // 14

// ---- Lane tokens (§1.6) ----
inline constexpr int kDefaultLaneNodes = 10;  // nodes per token (SEG_N_NODE)
inline constexpr int kNumLaneTypes = 3;       // [VEHICLE, BIKE, BUS]
inline constexpr int kNumMarkClasses = 3;     // [crossable, not crossable, unknown]
inline constexpr int kLaneTypeVehicle = 0;
inline constexpr int kLaneTypeBike = 1;
inline constexpr int kLaneTypeBus = 2;
inline constexpr int kMarkCrossable = 0;
inline constexpr int kMarkNotCrossable = 1;
inline constexpr int kMarkUnknown = 2;

// ---- Lane input channels, per node: LANES [N_l, nodes, kLaneChannels] (§1.10) ----
inline constexpr int kLaneCtrX = 0;  // node centre, token frame, m
inline constexpr int kLaneCtrY = 1;
inline constexpr int kLaneVecX = 2;  // node vector (next sample - sample), token frame, m
inline constexpr int kLaneVecY = 3;
inline constexpr int kLaneIntersect = 4;                          // is_intersection
inline constexpr int kLaneType = 5;                               // kNumLaneTypes one-hot channels
inline constexpr int kLaneCrossLeft = kLaneType + kNumLaneTypes;  // 8: left mark class
inline constexpr int kLaneCrossRight = kLaneCrossLeft + kNumMarkClasses;  // 11: right mark class
inline constexpr int kLaneHasLeft = kLaneCrossRight + kNumMarkClasses;    // 14: left neighbour
inline constexpr int kLaneHasRight = kLaneHasLeft + 1;                    // 15: right neighbour
inline constexpr int kLaneChannels = kLaneHasRight + 1;                   // 16

// ---- Relative positional encoding between tokens: RPE [kRpeChannels, N, N] (§1.8) ----
// Row i = sender, column j = receiver; tokens are actors then lanes.
inline constexpr int kRpeCosHeading = 0;  // cos(theta_i - theta_j)
inline constexpr int kRpeSinHeading = 1;  // sin(theta_i - theta_j)
inline constexpr int kRpeCosBearing = 2;  // cos(phi - theta_j), phi = atan2(ctr_j - ctr_i)
inline constexpr int kRpeSinBearing = 3;  // sin(phi - theta_j)
inline constexpr int kRpeDistance = 4;    // |ctr_j - ctr_i| * 2 / 100 (not clipped)
inline constexpr int kRpeChannels = 5;

}  // namespace jp::scene
