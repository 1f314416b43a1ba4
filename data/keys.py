"""Names and fixed numbers shared by the dataset, clip cache, bag and message code.

Every file name, array key, topic name and protocol constant that more than one module needs
lives here, so the corpus reader, the synthetic-corpus writer, the clip cache, the bag
converter and the ROS adapters cannot drift apart. Numbers are the paper's (appendices
"Dataset and preprocessing", "Tactile sensor layout", "Evaluation protocol") or FORMAT.md's.
"""

from __future__ import annotations

HANDS = ("left", "right")  # index 0 = left, 1 = right everywhere (arrays, embeddings, topics)


def per_hand(pattern: str) -> dict[str, str]:
    """A name that differs only by hand, from its pattern: ``per_hand("sensor_{}")`` is
    ``{"left": "sensor_left", "right": "sensor_right"}`` (keys in ``HANDS`` order)."""
    return {hand: pattern.format(hand) for hand in HANDS}


# --------------------------------------------------------------------------- corpus tree
SCENES = ("Home", "Office", "Outdoor", "Retail", "Workbench")
NON_TASK_DIRS = ("metadata",)  # under Home: not a task folder
SPLIT_FILE = "split.json"  # released split file; ignored by DTWM (the paper defines its own)
EPISODE_TIME_FORMAT = "%Y%m%d_%H%M%S"  # folder name is <this>_<mmm milliseconds>

CHEST_VIDEO = "chest.mp4"
LEFT_WRIST_VIDEO = "left.mp4"
RIGHT_WRIST_VIDEO = "right.mp4"
JQ_PRESSURE = "jq_pressure.json"
PRESSURE_GRIDS = "pressure_grids.npz"
WILOR_HANDS = "wilor_hands.json"
HAMER_HANDS = "hamer_hands.json"
VIVE_POSES = "vive_poses.json"

# jq_pressure.json / wilor_hands.json rows (JSON Lines)
KEY_TS = "ts"
KEY_FRAME_INDEX = "frame_index"
KEY_SENSOR = per_hand("sensor_{}")
KEY_QUAT = per_hand("quat_{}")
KEY_JOINTS = per_hand("{}_pos")

# pressure_grids.npz
KEY_GRID = per_hand("{}_pressure_grid")
KEY_BASELINE = per_hand("baseline_corrected_{}")
KEY_GRID_SIZE = "grid_size"
KEY_NUM_FRAMES = "num_frames"
KEY_TACTILE_MAX = "tactile_max"
KEY_BEND_MAX = "bend_max"
KEY_SEPARATE_NORMALIZATION = "separate_normalization"

# ------------------------------------------------------------------------------ geometry
GRID_SIZE = 21
ONHAND_CELLS = 217
RAW_CHANNELS = 256
NUM_CHANNELS = {"left": 138, "right": 147}
NUM_FLEXION = 15
NUM_JOINTS = 21
FINGERTIP_JOINTS = (4, 8, 12, 16, 20)
PALM_JOINTS = (0, 5, 9, 13, 17)
NUM_REGIONS = 6  # five fingertips, then the palm
# OpenPose hand bones (parent, child), wrist = 0
HAND_BONES = (
    (0, 1), (1, 2), (2, 3), (3, 4),
    (0, 5), (5, 6), (6, 7), (7, 8),
    (0, 9), (9, 10), (10, 11), (11, 12),
    (0, 13), (13, 14), (14, 15), (15, 16),
    (0, 17), (17, 18), (18, 19), (19, 20),
)
# Skeleton render colours (RGB). Pure red and green so colour thresholding separates the hands
# and grayscale tactile panels (the TouchWorld variant) never look like a hand.
HAND_COLORS = {"left": (255, 0, 0), "right": (0, 255, 0)}

CAMERA_H, CAMERA_W = 480, 640
FPS = 30.0
WILOR_FOCAL_SCALE = 5000.0 / 256.0  # WiLoR full-image focal = this * max(W, H) pixels

# -------------------------------------------------------------------------- preprocessing
CLIP_FRAMES = 49
OBSERVED_K = 12  # deployment: pixel frames 0..K observed
OBSERVE_FRAMES = OBSERVED_K + 1  # 13
PREDICT_FRAMES = CLIP_FRAMES - OBSERVE_FRAMES  # 36
TEMPORAL_GROUP = 4  # latent 0 = pixel 0; latent k = pixel frames 4k-3 .. 4k
LATENT_FRAMES = 1 + (CLIP_FRAMES - 1) // TEMPORAL_GROUP  # 13
CHUNK_LATENTS = 4  # prediction chunk, latent frames
TRAIN_K_CHOICES = tuple(range(4, 45, 4))  # K drawn uniformly from {4, 8, ..., 44}

CACHE_H, CACHE_W = 320, 432  # stored clip resolution (H x W)
MODEL_H, MODEL_W = 384, 512  # full model resolution

CONTACT_TAXEL_THRESHOLD = 0.05  # normalised pressure above which a taxel is pressed
CONTACT_AREA_FRACTION = 0.02  # hand in contact when more than this share of taxels is pressed
STD_FLOOR = 1e-3
STANDARDIZED_CLIP = 8.0
JOINT_ABS_MAX = 1000.0
MAX_INTERP_GAP = 30  # frames; longer joint gaps stay undrawn
MIN_HAND_PIXELS = 8  # centroid present only with at least this many pixels of the hand's colour
SESSION_GAP_S = 300.0  # session holdout: consecutive start times at most this far apart

INSTRUCTION_TEMPLATE = "egocentric first-person view of two hands {task}, hand-object manipulation"
NEGATIVE_PROMPT = "bad detailed"


def instruction_for_task(task: str) -> str:
    """The paper's fixed instruction template, underscores in the task name read as spaces."""
    return INSTRUCTION_TEMPLATE.format(task=task.replace("_", " ").strip())


# ------------------------------------------------------------------------- clip cache
CLIP_MANIFEST = "manifest.json"
CLIP_VIDEO = "video.mp4"  # per-clip compressed frames at CACHE_H x CACHE_W
CLIP_ARRAYS = "arrays.npz"  # per-clip numeric arrays, keys below
CLIP_KEY_PRESSURE = "pressure"  # (49, 2, 21, 21) float16, off-hand cells 0
CLIP_KEY_ONHAND = "onhand_mask"  # (2, 21, 21) bool
CLIP_KEY_JOINTS = "joints"  # (49, 2, 21, 3) float32, camera frame, metres, NaN = undrawn
CLIP_KEY_JOINTS_VALID = "joints_valid"  # (49, 2) bool, after gap filling
CLIP_KEY_CENTROIDS = "centroids"  # (49, 2, 2) float32 normalised (y, x) from the render
CLIP_KEY_CENTROID_VALID = "centroid_valid"  # (49, 2) bool
CLIP_KEY_REGIONS = "regions"  # (49, 2, 6, 3) float32: (x_px, y_px, valid)
CLIP_KEY_TIMESTAMPS = "timestamps"  # (49,) float64 epoch seconds

# ------------------------------------------------------------------------------- task
# (the ROS contract's topics, frame ids and diagnostics: dtwm_msg_adapters.contract)
MAX_TASK_CHARS = 2048  # longest task string accepted (on `task` and by the prompt encoder):
# umt5 truncates prompts at 512 tokens (about 2,000 characters of English), so a longer task
# can only be a mistake, and every distinct one costs an encoder pass and a cache entry

# ------------------------------------------------------- clip cache layout, splits, statistics
CLIP_DIR = "clips"  # clip folders: <cache>/clips/<scene>/<task>/<episode>/<NNN>/{video.mp4,arrays.npz}
CLIP_EPISODE_RECORD = "episode.json"  # per-episode record in the cache (resume, manifest rebuild)
SPLITS_DIR = "splits"  # <cache>/splits/<name>.txt, one clip id per line
SPLIT_TRAIN = "train"
SPLIT_HELDOUT_EPISODES = "heldout_episodes"
SPLIT_TRAINING_EPISODES = "training_episodes"
SPLIT_SESSION_HELDOUT = "session_heldout"
SPLIT_SUMMARY = "summary.json"
TASK_TIERS = ("same", "near_duplicate", "related", "ood")  # held-out task vs. training tasks
ID_TIERS = ("same", "near_duplicate", "related")  # in-distribution; "ood" is the rest
CHANNEL_STATS_FILE = "channel_stats.json"
CONTACT_TABLE_MD = "contact_table.md"
CONTACT_TABLE_JSON = "contact_table.json"
RELEASE_PREDICTOR_FILES = {1: "release_predictor_chunk1.json", 2: "release_predictor_chunk2.json"}
SLIP_WARNING_FILES = {"touch": "slip_warning.json", "vision": "slip_warning_vision.json"}
"""Checkpoint files of the slip and release warning (``slip_warning``) and its vision-only twin."""
# per-hand columns of contact_stats.release_features(...), input of ReleasePredictor
RELEASE_FEATURES = ("force", "contact_area", "trend", "in_contact")

# Diagnostics names and keys of the ROS contract: dtwm_msg_adapters.contract.
RELEASE_CHUNK_FRAMES = 16  # predicted frames per release chunk (chunk c = frames 16(c-1)+1 .. 16c)

# ------------------------------------------------------------------- skeleton / regions
# Last axis of skeleton.region_positions and of the clip cache's CLIP_KEY_REGIONS array.
REGION_COLUMNS = ("x_px", "y_px", "valid")
