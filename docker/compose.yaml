# One daemon with its cache and jobs on a named volume. Add a token for anything beyond a
# trusted network: put it in ./token and uncomment the two lines below.
services:
  evtorqued:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: evtorque:latest
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - evtorque-data:/var/lib/evtorque
    # command: ["--token-file", "/run/secrets/token"]
    # secrets: [token]
    restart: unless-stopped
volumes:
  evtorque-data: {}
