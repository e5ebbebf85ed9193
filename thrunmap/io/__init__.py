"""Every file format, its reader and writer side by side in one module.

MCAP logs (``logs``: ``LogReader``, ``LogWriter``) of the typed records every stage reads
(``records``), rosbag2 folders (``rosbag2``), CARMEN logs (``carmen``), map folders (``maps``),
topology folders and plan tables (``topology``), TUM trajectories (``tum``) and relation files
(``relations``). The lowest stage, below all others: it imports no stage and works on arrays and on
the records it defines itself.
"""

from __future__ import annotations

from .carmen import CarmenError, CarmenLog, CarmenOdom, CarmenScan, read_carmen
from .logs import METADATA_NAME, WORLD_ATTACHMENT, LogReader, LogWarning, LogWriter
from .maps import (
    FREE_THRESH,
    OCCUPIED_THRESH,
    GridLike,
    MapData,
    MapError,
    read_map,
    read_map_server,
    trinary,
    write_map,
)
from .records import LogData, OdomRecord, PeopleRecord, Record, ScanRecord, TopicNames
from .relations import Relation, read_relations
from .rosbag2 import bag_file
from .topology import (
    PLANS_FORMAT,
    GraphRecord,
    LineLike,
    LinkRecord,
    NodeLinkDoc,
    NodeRecord,
    PlanTables,
    Topology,
    TopologyFormatError,
    TopologyStatistics,
    node_link_data,
    read_plan_tables,
    read_topology,
    write_plan_tables,
    write_topology,
)
from .tum import read_tum, write_tum

__all__ = [
    "FREE_THRESH",
    "METADATA_NAME",
    "OCCUPIED_THRESH",
    "PLANS_FORMAT",
    "WORLD_ATTACHMENT",
    "CarmenError",
    "CarmenLog",
    "CarmenOdom",
    "CarmenScan",
    "GraphRecord",
    "GridLike",
    "LineLike",
    "LinkRecord",
    "LogData",
    "LogReader",
    "LogWarning",
    "LogWriter",
    "MapData",
    "MapError",
    "NodeLinkDoc",
    "NodeRecord",
    "OdomRecord",
    "PeopleRecord",
    "PlanTables",
    "Record",
    "Relation",
    "ScanRecord",
    "TopicNames",
    "Topology",
    "TopologyFormatError",
    "TopologyStatistics",
    "bag_file",
    "node_link_data",
    "read_carmen",
    "read_map",
    "read_map_server",
    "read_plan_tables",
    "read_relations",
    "read_topology",
    "read_tum",
    "trinary",
    "write_map",
    "write_plan_tables",
    "write_topology",
    "write_tum",
]
