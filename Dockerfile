# lsproj in a container: Debian 12, dependencies through the same setup script as everywhere else.
#   docker build -t lsproj .
#   docker run --rm -v "$PWD/data:/data" lsproj thin /data/scan.las -o /data/thinned.las
FROM debian:12-slim AS build
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends ca-certificates \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN LSPROJ_CMAKE_ARGS="-DLSPROJ_BUILD_TESTS=OFF -DLSPROJ_BUILD_PERF=OFF" scripts/setup.sh \
    && cmake --install build --prefix /opt/lsproj

FROM debian:12-slim
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends libtbb12 libpng16-16 libstdc++6 \
       libocct-data-exchange-7.6 libocct-modeling-algorithms-7.6 libocct-modeling-data-7.6 libocct-foundation-7.6 \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /opt/lsproj/bin/lsproj /usr/local/bin/lsproj
WORKDIR /data
ENTRYPOINT ["lsproj"]
CMD ["--help"]
