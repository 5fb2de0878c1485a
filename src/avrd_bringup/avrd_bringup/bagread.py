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


def stream_read(bag_dir: pathlib.Path | str) -> dict[str, object]:
    """Read a bag front to back with the streaming reader, as far as it goes: ``{"messages": n, "complete": bool,
    "topics": {topic: n}}``.

    For a bag whose writer was killed (SIGKILL: no footer, no summary, no metadata.yaml) the indexed reader of
    :func:`read_bag` refuses the file; this one returns every complete record before the cut (``complete``
    False), which is what "readable" can mean for it. A file that is not MCAP at all raises ``InvalidMagic``.
    """
    import struct

    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, Footer, Message
    from mcap.stream_reader import StreamReader

    topics: dict[int, str] = {}
    counts: dict[str, int] = {}
    complete = False
    with open(mcap_file(bag_dir), "rb") as fh:
        try:
            for record in StreamReader(fh).records:
                if isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = topics.get(record.channel_id, f"<channel {record.channel_id}>")
                    counts[topic] = counts.get(topic, 0) + 1
                elif isinstance(record, Footer):
                    complete = True
        except (EndOfFile, struct.error):  # cut in the middle of a record: everything before it counts
            complete = False
    return {"messages": sum(counts.values()), "complete": complete, "topics": counts}
