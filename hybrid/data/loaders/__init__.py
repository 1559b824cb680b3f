"""Dataset loaders: S3DIS rooms, ScanNet scenes, Matterport3D regions, folders of labeled
PLY files; :func:`open_dataset` picks the right one for a folder."""

from hybrid.data.loaders.matterport import (
    HouseInfo,
    MatterportDataset,
    read_house_file,
    read_matterport_region,
)
from hybrid.data.loaders.plyfolder import PlyFolderDataset
from hybrid.data.loaders.registry import DATASET_FORMATS, RoomSubset, detect_format, open_dataset
from hybrid.data.loaders.s3dis import S3DISDataset, read_s3dis_room, write_s3dis_room
from hybrid.data.loaders.scannet import (
    ScanNetDataset,
    read_label_map,
    read_scannet_scene,
    scannet_scene_dirs,
)
from hybrid.data.loaders.splits import split_rooms

__all__ = [
    "DATASET_FORMATS", "HouseInfo", "MatterportDataset", "PlyFolderDataset", "RoomSubset",
    "S3DISDataset", "ScanNetDataset", "detect_format", "open_dataset", "read_house_file",
    "read_label_map", "read_matterport_region", "read_s3dis_room", "read_scannet_scene",
    "scannet_scene_dirs", "split_rooms", "write_s3dis_room",
]
