"""Dataset loaders: S3DIS rooms, Matterport3D regions, folders of labeled PLY files."""

from hybrid.data.loaders.matterport import (
    HouseInfo,
    MatterportDataset,
    read_house_file,
    read_matterport_region,
)
from hybrid.data.loaders.plyfolder import PlyFolderDataset
from hybrid.data.loaders.s3dis import S3DISDataset, read_s3dis_room, write_s3dis_room

__all__ = [
    "HouseInfo", "MatterportDataset", "PlyFolderDataset", "S3DISDataset",
    "read_house_file", "read_matterport_region", "read_s3dis_room", "write_s3dis_room",
]
