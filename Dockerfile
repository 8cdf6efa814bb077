# cmdshape: the server and its page in a slim image.
#
#   docker build -t cmdshape .
#   docker run --rm -p 127.0.0.1:8080:8080 cmdshape
#
# Multi-stage, cargo-chef style: the dependency graph is cooked in its own layer, so a change
# to the sources rebuilds only the crate.

ARG RUST_VERSION=1.95

FROM rust:${RUST_VERSION}-bookworm AS chef
RUN cargo install cargo-chef --locked
WORKDIR /app

FROM chef AS planner
COPY . .
RUN cargo chef prepare --recipe-path recipe.json

FROM chef AS builder
COPY --from=planner /app/recipe.json recipe.json
RUN cargo chef cook --release --recipe-path recipe.json
COPY . .
RUN cargo build --release --locked --bin cmdshape

FROM debian:bookworm-slim AS runtime
RUN apt-get update \
    && apt-get install -y --no-install-recommends ca-certificates curl \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --home-dir /app cmdshape
WORKDIR /app
COPY --from=builder /app/target/release/cmdshape /usr/local/bin/cmdshape
# askama compiles templates/ and the server embeds static/ into the binary: the image
# needs nothing else.
USER cmdshape
# Inside the container only: listen on every interface of the container's own network.
# The health check asks for 127.0.0.1, which is always answered; a published port is
# reached as localhost (other host names need CMDSHAPE_ALLOW_HOST).
ENV CMDSHAPE_ADDR=0.0.0.0 \
    CMDSHAPE_PORT=8080 \
    RUST_LOG=cmdshape=info,tower_http=info,warn
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s --start-period=5s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
STOPSIGNAL SIGTERM
ENTRYPOINT ["cmdshape"]
CMD ["serve"]
