# syntax=docker/dockerfile:1
# trajopt-service in a container.
#
#   docker build -t trajopt-service .
#   docker run --rm -p 127.0.0.1:50051:50051 -p 127.0.0.1:9464:9464 trajopt-service
#
# deploy/image-test.sh builds it with podman and runs it for real (health,
# a plan through the published port, the user, the size); with podman, build
# with --format docker, or the OCI format drops the HEALTHCHECK.
#
# The default CMD serves plaintext gRPC without tokens: a try-out on this
# host, hence the ports published on 127.0.0.1 only. The deployments
# (deploy/compose, deploy/k8s) add TLS and per-tenant tokens from secrets.
#
# Build stage: Debian 12 with exactly the packages CI installs (the same
# deploy/install-deps.sh), Release, only the two binaries, JOBS parallel
# compiles (--build-arg JOBS=N; 2 by default), ccache kept in a build cache
# mount so that a rebuild after a source edit recompiles only what changed.
# Runtime stage: Debian 12 slim with only the shared libraries the binaries
# load (ldd + dpkg -S on the built binaries; tests/deploy checks the list),
# the binaries, and the demo robot in share/trajopt/models, where
# trajopt-server looks by default (bin/../share/trajopt/models).

FROM debian:12 AS build
WORKDIR /src
# The dependency layer first, so that source edits do not reinstall it.
COPY deploy/install-deps.sh deploy/install-deps.sh
RUN bash deploy/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
ARG JOBS=2
RUN --mount=type=cache,target=/ccache \
    export CCACHE_DIR=/ccache \
 && cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release \
          -DTRAJOPT_BUILD_TESTS=OFF -DTRAJOPT_BUILD_BENCH=OFF \
 && cmake --build /build -j"${JOBS}" --target trajopt-server trajopt \
 && cmake --install /build --prefix /opt/trajopt --strip

FROM debian:12-slim AS runtime
# One line per runtime package; each provides libraries that `ldd` lists for
# trajopt-server or trajopt.
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libabsl20220623 \
      libassimp5 \
      libbrotli1 \
      libbullet3.24 \
      libbullet-extras3.24 \
      libc-ares2 \
      libc6 \
      libccd2 \
      libconsole-bridge1.0 \
      libcpp-httplib0.11 \
      libdraco7 \
      libfcl0.7 \
      libfmt9 \
      libgcc-s1 \
      libgrpc++1.51 \
      libgrpc29 \
      libminizip1 \
      liboctomap1.9 \
      libprotobuf32 \
      libqhull-r8.0 \
      libre2-9 \
      libseccomp2 \
      libspdlog1.10 \
      libssl3 \
      libstdc++6 \
      libtinyxml2-9 \
      libtinyxml2.6.2v5 \
      liburdfdom-model3.0 \
      libyaml-cpp0.7 \
      zlib1g \
 && rm -rf /var/lib/apt/lists/*
RUN useradd --system --uid 10001 --user-group --no-create-home \
            --shell /usr/sbin/nologin trajopt
COPY --from=build /opt/trajopt /opt/trajopt
ENV PATH=/opt/trajopt/bin:$PATH
USER 10001:10001
# gRPC, Prometheus /metrics.
EXPOSE 50051 9464
# The standard grpc.health.v1 service, through the CLI (it needs no token).
# With TLS on, set TRAJOPT_TLS_CA to the CA file (and TRAJOPT_CLIENT_CERT,
# TRAJOPT_CLIENT_KEY under --tls-client-ca): the CLI reads them. If you
# change the --listen port, change it here too.
HEALTHCHECK --interval=10s --timeout=5s --start-period=15s --retries=3 \
  CMD ["/opt/trajopt/bin/trajopt", "--server", "127.0.0.1:50051", "--timeout-s", "3", "health"]
# SIGTERM drains (--drain-grace-s) and exits 0; give `docker stop -t` more
# than that.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/opt/trajopt/bin/trajopt-server"]
CMD ["--listen=0.0.0.0:50051", "--metrics-listen=0.0.0.0:9464", "--log-format=json"]
