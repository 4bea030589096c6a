"""LeRobot's dataset v3.0 layout, written and read without the ``lerobot`` package.

``lerobot`` cannot be installed beside this project's pins (Python >= 3.12,
an older torch), so the layout is written directly with pyarrow and the
ffmpeg binary of ``imageio-ffmpeg``, and read back by this module's own
loader. The files (``CODEBASE_VERSION = "v3.0"``, lerobot 0.6's
``datasets/utils.py``)::

    meta/info.json                                      codebase_version, fps, features, totals, paths, ...
    meta/stats.json                                     per feature: min max mean std count q01 q10 q50 q90 q99
    meta/tasks.parquet                                  task (the pandas index), task_index
    meta/episodes/chunk-000/file-000.parquet            one row per episode (below)
    data/chunk-{c:03d}/file-{f:03d}.parquet             one row per frame, episodes contiguous
    videos/observation.images.<cam>/chunk-{c:03d}/file-{f:03d}.mp4

Frames. Every row carries ``timestamp`` (float32, ``frame_index / fps``),
``frame_index``, ``episode_index``, ``index`` (the row's place in the whole
dataset) and ``task_index`` (int64), then the dataset's own features. A
feature of shape ``(1,)`` is a plain column; shape ``(d,)`` a fixed-size list;
``(d1, d2, ...)`` nested fixed-size lists, outermost axis first (what
``datasets.Array2D`` reads). Video features have no column: frame i of an
episode is the frame at ``from_timestamp + i / fps`` of its camera's mp4.

Episodes (``meta/episodes``): ``episode_index``, ``tasks`` (list of
strings), ``length``, ``data/chunk_index``, ``data/file_index``,
``dataset_from_index``, ``dataset_to_index`` (exclusive),
``videos/<key>/chunk_index``, ``file_index``, ``from_timestamp``,
``to_timestamp`` per camera, ``meta/episodes/chunk_index``, ``file_index``,
then the writer's extra columns (the demonstrations add ``success``,
``seed``, ``end``, ...). LeRobot's per-episode ``stats/...`` columns are not
written: ``meta/stats.json`` holds the dataset's.

Data files are zstd-compressed with the BYTE_STREAM_SPLIT encoding on the
float columns (standard Parquet, read by any pyarrow): the (H, 14) action
labels dominate a frame (3.4 KB raw) and this stores them in 1.4 KB, against
2.2 KB with pyarrow's default snappy and plain encoding.

Files roll over as LeRobot's do: a data file once it reaches
``data_files_size_in_mb`` (100), a camera's mp4 at ``video_files_size_in_mb``
(200), checked between episodes (an episode never spans two files; a video's
size is what ffmpeg has flushed, some hundred KB behind), and file
``chunks_size`` (1000) of a chunk opens the next chunk.

A closed dataset can be continued (``DatasetWriter(..., append=True)``,
:mod:`.append`): its files stay as they are, new episodes go into new files, and
the statistics are replayed from the stored frames, so two goes give the
dataset of one.

Statistics (``meta/stats.json``): of the stored values, over every frame (min, max, mean, std
exactly, the quantiles q01 ... q99 over at most ``stat_frames`` evenly spaced
frames per episode), per element of the feature's shape; a feature declared
``padded_by`` a boolean pad feature (``action_chunk`` by ``action_chunk_is_pad``) is
reduced over its unpadded steps too, so its statistics have the shape of one
step (the action's: (14,)) and ``count`` is the number of unpadded steps.
Camera statistics are LeRobot's: per channel, shape (3, 1, 1), pixel values
scaled to [0, 1], over ``image_stat_frames`` evenly spaced frames per episode
(quantiles over every 4th pixel of those). ``count`` is per frame otherwise.

Video codec. ``libx264rgb`` with ``-crf 0`` (lossless H.264 in RGB, High 4:4:4
Predictive profile, preset veryfast): the frames decode back bit-identical.
At 96 x 96 it costs 2-3 KB per frame (raw: 27 KB; lossy yuv420p at crf 18:
0.2 KB but errors up to 80 levels, and even x264 at crf 0 in yuv444p is off by
up to 2 levels from the colour conversion). Any ffmpeg (PyAV, torchcodec,
LeRobot's decoders) reads it; browsers do not play 4:4:4 H.264. The stream is
coded as planar GBR, and ``info.json`` says so (``video.pix_fmt: gbrp``, what a
decoder reports); LeRobot's ``get_video_info``, which only knows names with
``rgb`` or ``yuv`` in them, cannot count its channels (``video.channels`` is 3).

``feature_cache`` turns a dataset into the ``data.FeatureCache`` that
``python -m dele.train`` reads: the frozen encoders run once over the
frames, every ``stride``-th frame (and each episode's last) is kept, and the
future-latent target of frame t is frame ``min(t + H, last)``.
``python -m dele.lerobot_v3 features DATA --out CACHE`` does it from the shell.

Modules, one concept each: ``layout`` (names, paths, ``Feature``, Arrow
columns, ``DatasetLayoutError``), ``video`` (the codec, mp4 in and out),
``stats`` (the statistics of ``meta/stats.json``), ``writer``
(``DatasetWriter``), ``meta`` (the ``meta/`` files it writes at close),
``reader`` (``LeRobotV3Dataset``), ``features`` (``training_rows``,
``feature_cache``); ``python -m dele.lerobot_v3`` is ``__main__``.
"""

from .features import feature_cache, training_rows
from .layout import (
    CODEBASE_VERSION,
    DATA_PATH,
    DEFAULT_CHUNK_SIZE,
    DEFAULT_DATA_FILE_SIZE_IN_MB,
    DEFAULT_VIDEO_FILE_SIZE_IN_MB,
    DTYPES,
    EPISODES_PATH,
    INDEX_FEATURES,
    INFO_KEYS,
    INFO_PATH,
    STAT_KEYS,
    STATS_PATH,
    TASKS_PATH,
    VIDEO_PATH,
    DatasetLayoutError,
    Feature,
    default_features,
)
from .reader import EpisodeInfo, LeRobotV3Dataset, VideoSpan
from .video import LOSSLESS, VideoCodec, decode_video
from .writer import DatasetWriter, EpisodeBuffer

__all__ = [
    "CODEBASE_VERSION",
    "DATA_PATH",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_DATA_FILE_SIZE_IN_MB",
    "DEFAULT_VIDEO_FILE_SIZE_IN_MB",
    "DTYPES",
    "EPISODES_PATH",
    "INDEX_FEATURES",
    "INFO_KEYS",
    "INFO_PATH",
    "LOSSLESS",
    "STATS_PATH",
    "STAT_KEYS",
    "TASKS_PATH",
    "VIDEO_PATH",
    "DatasetLayoutError",
    "DatasetWriter",
    "EpisodeBuffer",
    "EpisodeInfo",
    "Feature",
    "LeRobotV3Dataset",
    "VideoCodec",
    "VideoSpan",
    "decode_video",
    "default_features",
    "feature_cache",
    "training_rows",
]
