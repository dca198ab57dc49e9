# Robot models every replica registers at start (--model-dir=/models): each
# NAME.urdf (with NAME.srdf and its meshes beside it) in the volume or one
# folder below. ReadOnlyMany so that all replicas, on any node, mount the same
# files (NFS, CephFS, a cloud file store, ...). Fill it once, e.g. from a
# throwaway pod that mounts it read-write (`kubectl cp`). The demo robot is
# built into the image and needs no volume.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: trajopt-models
spec:
  accessModes: [ReadOnlyMany]
  resources:
    requests:
      storage: 1Gi
