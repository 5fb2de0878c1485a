"""Read an AVRD bag back with the independent readers Foxglove's ecosystem uses: ``mcap`` + ``mcap-ros2-support``."""
from __future__ import annotations

import pathlib


def mcap_file(bag_dir: pathlib.Path | str) -> pathlib.Path:
    files = sorted(pathlib.Path(bag_dir).glob("*.mcap"))
    if len(files) != 1:
        raise FileNotFoundError(f"expected one .mcap file in {bag_dir}, found {[f.name for f in files]}")
    return files[0]


def read_bag(bag_dir: pathlib.Path | str, topics: set[str] | None = None) -> dict[str, list]:
    """Every message, decoded: ``{topic: [(log_time_ns, message), ...]}`` in log order."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {}
    with open(mcap_file(bag_dir), "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out
