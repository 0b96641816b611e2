"""The channel's CSV records: ``<channel>_graph.csv``, ``<probe>_rx.csv``, ``<probe>_rss.csv``.

Times are s sim time, written from the bus's integer µs (``round(t_s * 1e6)`` gives the µs back).
"""

from __future__ import annotations

from bridge.records import column, record


@record
class GraphRecord:
    """``<channel>_graph.csv`` (channel.service): the connectivity graph, one row per step."""

    t_s: float = column("sim time of the poses", unit="s")
    connectivity_index: float = column("relative connectivity index of (3.24), 0-1, rounded to 1e-6")
    rank: int = column("rank of the graph Laplacian")
    n_components: int = column("connected components")
    edges: int = column("links up")


@record
class RxRecord:
    """``<probe>_rx.csv`` (channel.probe): one row per payload received."""

    t_s: float = column("step time of delivery to the mission", unit="s")
    message_id: int = column("the sender's message id")
    src: str = column("the sending node")
    medium: str = column("rf or optical")
    hops: int = column("links the payload crossed")
    size_bytes: int = column("payload size", unit="B")
    sent_t_s: float = column("the step its sender published it", unit="s")
    delivered_t_s: float = column("the end of the step the channel delivered it", unit="s")
    intact: bool = column("the bytes are the ones sent", unit="1/0")


@record
class RssRecord:
    """``<probe>_rss.csv`` (channel.probe): per step and watched neighbour."""

    t_s: float = column("step time", unit="s")
    measured_t_s: float = column("sim time of the poses measured", unit="s")
    neighbour: str = column("the watched neighbour")
    pair_rss_dbw: float = column("received power of the pair's best antenna (Table 3.1's threshold v), "
                                 "rounded to 1e-4", unit="dBW")
    connected: bool = column("at or above the channel's threshold", unit="1/0")
