# evtorque: multi-stage build on Debian 12. The build stage runs what CI runs (tools/deps.sh,
# then make build, and the dashboard's Plotly); the runtime stage holds the binaries, the dashboard and the schemas, and
# runs evtorqued as a non-root user.
FROM debian:bookworm AS build
WORKDIR /src
COPY . .
RUN sh tools/deps.sh build dashboard && make build dashboard

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends libcjson1 libnettle8 libdouble-conversion3 libmicrohttpd12 libsqlite3-0 libmimalloc2.0 curl \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --home /var/lib/evtorque --create-home evtorque
COPY --from=build /src/build/evtorqued /src/build/evtorque /usr/local/bin/
COPY --from=build /src/static /usr/share/evtorque/static
USER evtorque
WORKDIR /var/lib/evtorque
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --retries=3 CMD curl -fsS http://127.0.0.1:8080/api/v1/health || exit 1
ENTRYPOINT ["evtorqued", "--bind", "0.0.0.0", "--allow-remote", "--port", "8080", \
            "--db", "/var/lib/evtorque/evtorque.db", "--static", "/usr/share/evtorque/static"]
