{
  "openapi": "3.1.0",
  "x-format-note": "This document is written in the JSON subset of YAML 1.2: it is JSON, and any YAML 1.2 reader takes it as the same data, so that tests/api/openapi_test.c reads it with jansson. Keep it JSON when editing.",
  "info": {
    "title": "dsond",
    "version": "0.1.0",
    "summary": "World transforms of DAZ DSON figures over HTTP",
    "description": "dsond ingests DSON files (.dsf, .duf) into an SQLite cache and answers world-transform queries.\n\nEvery answer with a body is JSON (`application/json`), except /metrics (Prometheus text), GET /v1/transforms.svg (`image/svg+xml`) and GET / to a browser (the pose page, `text/html`); a 304 has no body; every error `application/problem+json` (schema Problem) with a stable `code`, and every response carries `X-Request-ID`. A URL with a NUL byte anywhere (raw, or `%00`), or with a `%` not followed by two hex digits in its path (a `%` itself is `%25`), answers 400 `invalid-path` before any route is looked at. A path no route has answers 404 `route-not-found`; a method the path does not take answers 405 `method-not-allowed` with an `Allow` header. Every GET route answers HEAD as well. Writes (PUT, POST and DELETE of files, POST /v1/scan) need `Authorization: Bearer TOKEN` when the server was given --token-file.\n\nOn any route, before it is routed, the HTTP layer refuses (and closes the connection): HTTP versions other than 1.0 and 1.1 (505 `http-version-not-supported`), two different Content-Length values or Content-Length with Transfer-Encoding (400 `invalid-content-length`), a Transfer-Encoding other than chunked alone (400 `invalid-transfer-encoding`, 501 `unsupported-transfer-encoding`), a request target past 16 KiB (--max-target-bytes; 414 `uri-too-long`) and a request line and headers past 32 KiB (--max-head-bytes; 431 `headers-too-large`); an upload without Content-Length or chunked is 411 `length-required`. A request whose line and headers take longer than --header-timeout, or whose body averages less than --min-body-rate after that, is answered 408 (`header-timeout`, `body-timeout`) and its connection closed. Connections beyond --max-connections are answered 503 `too-many-connections` with `Retry-After: 1`, except GET /healthz. What libmicrohttpd 0.9.75 would refuse itself is refused first, as problem+json: a request line with no space (400 `invalid-path`), without a version or with one that is not HTTP/1.x (505 `http-version-not-supported`), a header line without a colon (400 `invalid-header`), a Content-Length that is not decimal digits (400 `invalid-content-length`) or past 2^64 (413 `body-too-large`), a chunk size that is not hexadecimal (400 `invalid-transfer-encoding`) or past 2^64 (413 `body-too-large`); on every request of a keep-alive connection: see the README, \"HTTP-level refusals and slow clients\".\n\nExamples: each named example of a response is a request that gets that response from a fresh server that has the demo figure (`deploy/demo/DemoFigure.dsf`, content path `/data/dsond/Demo/DemoFigure.dsf`), its morphs (`deploy/demo/DemoMorphs.dsf`, content path `/data/dsond/Demo/Morphs/DemoMorphs.dsf`) and the demo scene (`deploy/demo/DemoScene.duf`, content path `/Scenes/dsond/DemoScene.duf`), an empty content root and a token file; its parameters and body are the examples of the same name, path templates filled in with them and percent-encoded, and operations with `security` send the token. Example answers are shortened where lists are long. tests/api/openapi_test.c sends them all and checks status, media type, problem code, headers and schema.\n\nBrowsers and clients, on every route. Answers of 1 KiB or more are compressed when Accept-Encoding allows gzip or deflate (q-values honoured; a coding the client names wins over identity it does not name), with `Content-Encoding`; every answer carries `Vary: Accept-Encoding` (GET /: `Accept, Accept-Encoding`). Each coding is a representation with its own ETag: the identity tag's hash followed by `-gzip` or `-deflate`, and If-None-Match is compared with the tag of the coding being sent. An `Accept` that excludes what the route answers (application/json; text/plain for /metrics, image/svg+xml for /v1/transforms.svg; GET / takes text/html too) is 406 `not-acceptable`, as is an Accept-Encoding that refuses identity and allows neither gzip nor deflate. `Host` must name dsond: on a loopback --listen, localhost, a loopback address, the --listen host or an --allowed-host, else 421 `misdirected-host` (no web page can reach a loopback cache through a name of its own, DNS rebinding); on other addresses Host is checked only when --allowed-host is given, IP addresses then passing too; a Host that is not a host, or two of them, or none in an HTTP/1.1 request, is 400 `invalid-host`. OPTIONS answers every route with 204 and `Allow`; a CORS preflight (Origin and Access-Control-Request-Method) from a --cors-origin also gets the methods and headers it may use, one from another origin 403 `origin-not-allowed`. Answers to a --cors-origin carry `Access-Control-Allow-Origin` and `Access-Control-Expose-Headers`, and with --cors-origin every answer has `Vary: Accept-Encoding, Origin`. A write carrying an Origin that is neither a --cors-origin nor dsond's own (where Host is checked) is 403 `origin-not-allowed`; one whose Content-Type is not application/json, application/gzip, application/x-gzip, application/zlib or application/octet-stream (none at all is fine: curl -T) is 415 `unsupported-media-type`, so that no form can write; a body whose Content-Encoding is not identity, gzip, x-gzip or deflate (one coding) is 415 `unsupported-content-encoding`. The bytes decide how a body decodes (gzip, zlib or plain), for POST /v1/transforms as for uploads, within --max-inflated-bytes. Writes answer the stored file's tag in `ETag` (its sha256, quoted) and 201 a `Location`; PUT and DELETE of files take `If-Match` and `If-None-Match` (412 `precondition-failed`)."
  },
  "servers": [
    {
      "url": "http://127.0.0.1:8080",
      "description": "make run"
    }
  ],
  "tags": [
    {
      "name": "operations",
      "description": "probes, the index and metrics"
    },
    {
      "name": "files",
      "description": "uploading, listing and deleting DSON files"
    },
    {
      "name": "nodes",
      "description": "reading nodes and references"
    },
    {
      "name": "modifiers",
      "description": "modifier definitions (morph dials, controllers, aliases) and their formulas"
    },
    {
      "name": "scan",
      "description": "content roots"
    },
    {
      "name": "transforms",
      "description": "world transforms"
    },
    {
      "name": "browsers",
      "description": "OPTIONS, CORS preflights"
    },
    {
      "name": "replicas",
      "description": "the change feed and snapshots, for read replicas and backends"
    }
  ],
  "paths": {
    "/": {
      "get": {
        "operationId": "getIndex",
        "summary": "The pose page for browsers; the service, its version and its routes for everything else",
        "description": "Content negotiation on `Accept`: a request whose Accept names `text/html` (with a q above 0), as browsers send it, gets the pose page (HTML and JavaScript embedded in the binary, nothing loaded from elsewhere; its Content-Security-Policy allows its one script by hash and connections to dsond only): pick a figure or a scene instance, move the rotation sliders of a bone (click a joint to select it) and the figure's dials, and the page redraws GET /v1/transforms.svg. Any other Accept (curl's `*/*`, none, `application/json`) gets the JSON index. Both answers carry `Vary: Accept`.",
        "tags": ["operations"],
        "parameters": [
          {
            "name": "Accept",
            "in": "header",
            "required": false,
            "description": "`text/html` (what browsers send) for the page; anything else for the JSON index",
            "schema": {
              "type": "string"
            },
            "examples": {
              "page": {
                "summary": "What a browser asks for",
                "value": "text/html,application/xhtml+xml,application/xml;q=0.9,*/*;q=0.8"
              }
            }
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "the page (text/html) or the index (application/json)",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/Index"
                },
                "examples": {
                  "index": {
                    "summary": "The index",
                    "value": {
                      "service": "dsond",
                      "version": "0.1.0",
                      "routes": ["GET / (the pose page to browsers)", "GET /healthz", "GET /readyz", "GET /metrics", "GET /v1/files?type=&since=", "POST /v1/files", "PUT /v1/files/{path}", "GET /v1/files/{path}", "GET /v1/files/{path}/nodes", "GET /v1/files/{path}/modifiers", "DELETE /v1/files/{path}", "GET /v1/nodes?uri=", "GET /v1/nodes?name=&label=&type=&file=&kind=", "GET /v1/modifiers?uri=", "GET /v1/unresolved", "GET|POST /v1/scan", "GET|POST /v1/transforms", "GET /v1/transforms.svg"]
                    }
                  }
                }
              },
              "text/html": {
                "schema": {
                  "type": "string",
                  "description": "the pose page, server/ui.html as built into this dsond"
                },
                "examples": {
                  "page": {
                    "summary": "What a browser asks for",
                    "value": "<!doctype html>"
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      },
      "options": {
        "operationId": "optionsIndex",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/healthz": {
      "get": {
        "operationId": "getLiveness",
        "summary": "Liveness",
        "description": "200 while the process serves HTTP; touches nothing else. For liveness and startup probes.",
        "tags": ["operations"],
        "parameters": [
          {
            "name": "X-Request-ID",
            "in": "header",
            "required": false,
            "description": "echoed when it is 1-64 characters of [A-Za-z0-9._-]; otherwise the server makes one",
            "schema": {
              "type": "string",
              "pattern": "^[A-Za-z0-9._-]{1,64}$"
            },
            "examples": {
              "traced": {
                "summary": "With the caller's request id, which comes back in X-Request-ID",
                "value": "probe-0001"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "alive",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "type": "object",
                  "required": ["status"],
                  "properties": {
                    "status": {
                      "const": "ok"
                    }
                  }
                },
                "examples": {
                  "live": {
                    "summary": "Alive",
                    "value": {
                      "status": "ok"
                    }
                  },
                  "traced": {
                    "summary": "With the caller's request id, which comes back in X-Request-ID",
                    "value": {
                      "status": "ok"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      },
      "options": {
        "operationId": "optionsHealthz",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/readyz": {
      "get": {
        "operationId": "getReadiness",
        "summary": "Readiness",
        "description": "200 when the cache answers and its schema is current; 503 `draining` from the stop signal on (see --drain-delay), so load balancers move away before the server stops; 503 `insufficient-storage` from a write that found the disk full until space is back (the storage reserve whole and a 1 MiB write fitting).",
        "tags": ["operations"],
        "parameters": [
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "ready",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "type": "object",
                  "required": ["status", "schema"],
                  "properties": {
                    "status": {
                      "const": "ready"
                    },
                    "schema": {
                      "type": "integer",
                      "description": "the cache's schema version"
                    }
                  }
                },
                "examples": {
                  "ready": {
                    "summary": "Ready",
                    "value": {
                      "status": "ready",
                      "schema": 3
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "503": {
            "description": "Not ready: take the server out of rotation (a cache failure answers 503 here, not 500; so does a full disk, until space is back). Codes: `not-ready`, `draining`, `cache-open`, `cache-error`, `cache-busy`, `insufficient-storage`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["not-ready", "draining", "cache-open", "cache-error", "cache-busy", "insufficient-storage"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsReadyz",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/metrics": {
      "get": {
        "operationId": "getMetrics",
        "summary": "Prometheus metrics",
        "description": "The text exposition format 0.0.4: build info, requests by route template, method and status, request durations, bytes, ingests, the scan, the cache's files, nodes and unresolved references, the rig cache (entries, bytes, hits, builds, invalidations, evictions), in-flight requests, open connections, draining.",
        "tags": ["operations"],
        "parameters": [
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "the metrics",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "text/plain; version=0.0.4; charset=utf-8": {
                "schema": {
                  "type": "string"
                },
                "examples": {
                  "scrape": {
                    "summary": "A scrape",
                    "value": "# HELP dsond_build_info always 1; the labels say which dsond this is\n# TYPE dsond_build_info gauge\ndsond_build_info{version=\"0.1.0\",commit=\"86f24a0\"} 1\n# HELP dsond_http_requests_total HTTP requests by route template, method and status (\"aborted\": no answer was sent)\n# TYPE dsond_http_requests_total counter\ndsond_http_requests_total{route=\"/v1/files/{path}\",method=\"PUT\",status=\"201\"} 1\n# HELP dsond_cache_files files in the cache\n# TYPE dsond_cache_files gauge\ndsond_cache_files 1\n# HELP dsond_cache_nodes nodes in the cache\n# TYPE dsond_cache_nodes gauge\ndsond_cache_nodes 22\n# HELP dsond_cache_unresolved_references parent and source references whose target is not in the cache\n# TYPE dsond_cache_unresolved_references gauge\ndsond_cache_unresolved_references 0\n# HELP dsond_rig_cache_entries rig cache entries held in memory: compiled rigs, parsed pose presets, presets bound to a rig (builds in progress included)\n# TYPE dsond_rig_cache_entries gauge\ndsond_rig_cache_entries 1\n# HELP dsond_rig_cache_bytes memory the rig cache holds, roughly, in bytes (at most --rig-cache-bytes)\n# TYPE dsond_rig_cache_bytes gauge\ndsond_rig_cache_bytes 65871\n# HELP dsond_rig_cache_hits_total rig cache lookups answered by an entry already built (a query looks up its rig, and with a pose also the preset and its binding)\n# TYPE dsond_rig_cache_hits_total counter\ndsond_rig_cache_hits_total 41\n# HELP dsond_rig_cache_builds_total rig cache entries built from the SQLite cache, kept or not\n# TYPE dsond_rig_cache_builds_total counter\ndsond_rig_cache_builds_total 2\n# HELP dsond_rig_cache_invalidations_total rig cache entries dropped because a file they depend on was written (all of them when another process wrote the SQLite cache)\n# TYPE dsond_rig_cache_invalidations_total counter\ndsond_rig_cache_invalidations_total 1\n# HELP dsond_rig_cache_evictions_total rig cache entries dropped, least recently used first, to stay within --rig-cache-bytes\n# TYPE dsond_rig_cache_evictions_total counter\ndsond_rig_cache_evictions_total 0\n"
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "500": {
            "description": "The metrics could not be rendered. Codes: `out-of-memory`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["out-of-memory"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsMetrics",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/files": {
      "get": {
        "operationId": "listFiles",
        "summary": "List the files in the cache",
        "description": "By content path, in pages; `type` and `since` filter (through indexes: by type, the type's files in path order; since alone, the files written since then, sorted).",
        "tags": ["files"],
        "parameters": [
          {
            "name": "limit",
            "in": "query",
            "required": false,
            "description": "page size, in decimal digits (no sign, no space)",
            "schema": {
              "type": "integer",
              "minimum": 1,
              "maximum": 1000,
              "default": 100
            },
            "examples": {
              "first-page": {
                "summary": "The first page, one file a page",
                "value": 1
              },
              "bad-limit": {
                "summary": "A limit out of range",
                "value": 0
              }
            }
          },
          {
            "$ref": "#/components/parameters/Cursor"
          },
          {
            "name": "type",
            "in": "query",
            "required": false,
            "description": "only files whose `asset_info.type` is this, exactly (`figure`, `modifier`, `scene`, `preset_pose`, `wearable`, `character`...)",
            "schema": {
              "type": "string"
            },
            "examples": {
              "figures": {
                "summary": "The figures",
                "value": "figure"
              }
            }
          },
          {
            "name": "since",
            "in": "query",
            "required": false,
            "description": "only files created or replaced at or after this RFC 3339 date-time (`2024-05-01T12:00:00Z`, an offset or fractional seconds allowed; write `+` as `%2B`: a `+` in a query string is a space, which is read as `+` here); compared to `ingested_at` to the millisecond",
            "schema": {
              "type": "string",
              "format": "date-time"
            },
            "examples": {
              "since": {
                "summary": "Files written since the start of 2024 (in UTC+1)",
                "value": "2024-01-01T00:00:00+01:00"
              },
              "bad-since": {
                "summary": "A date that is not RFC 3339",
                "value": "yesterday"
              }
            }
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          },
          {
            "name": "Host",
            "in": "header",
            "required": false,
            "description": "set by every client from the URL; a name that is not dsond's is 421",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-host": {
                "summary": "A page's own name, pointed at the loopback address (DNS rebinding)",
                "value": "rebind.evil.example"
              }
            }
          }
        ],
        "responses": {
          "200": {
            "description": "a page of files",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/FileList"
                },
                "examples": {
                  "first-page": {
                    "summary": "The first page, one file a page",
                    "value": {
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "path": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "bytes": 54519,
                          "inflated_bytes": 54519,
                          "encoding": "plain",
                          "file_version": "0.6.0.0",
                          "asset_id": "/data/dsond/Demo/DemoFigure.dsf",
                          "asset_type": "figure",
                          "nodes": 22,
                          "modifiers": 0,
                          "formulas": 0,
                          "generation": 1,
                          "ingested_at": "2026-12-14T04:44:07.399Z"
                        }
                      ],
                      "next": null
                    }
                  },
                  "figures": {
                    "summary": "The figures",
                    "value": {
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "path": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "bytes": 54519,
                          "inflated_bytes": 54519,
                          "encoding": "plain",
                          "file_version": "0.6.0.0",
                          "asset_id": "/data/dsond/Demo/DemoFigure.dsf",
                          "asset_type": "figure",
                          "nodes": 22,
                          "modifiers": 0,
                          "formulas": 0,
                          "generation": 1,
                          "ingested_at": "2026-12-14T04:44:07.399Z"
                        }
                      ],
                      "next": null
                    }
                  },
                  "since": {
                    "summary": "Files written since the start of 2024 (in UTC+1)",
                    "value": {
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "path": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "bytes": 54519,
                          "inflated_bytes": 54519,
                          "encoding": "plain",
                          "file_version": "0.6.0.0",
                          "asset_id": "/data/dsond/Demo/DemoFigure.dsf",
                          "asset_type": "figure",
                          "nodes": 22,
                          "modifiers": 0,
                          "formulas": 0,
                          "generation": 1,
                          "ingested_at": "2026-12-14T04:44:07.399Z"
                        }
                      ],
                      "next": null
                    }
                  }
                }
              }
            }
          },
          "400": {
            "description": "A bad `limit`, `cursor` or `since`, a `type` that is not UTF-8, or a URL with a NUL byte. Codes: `invalid-parameter`, `invalid-utf8`, `invalid-path`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-parameter", "invalid-utf8", "invalid-path"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "bad-since": {
                    "summary": "A date that is not RFC 3339",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "since \"yesterday\" is not an RFC 3339 date-time such as 2024-05-01T12:00:00Z",
                      "field": "since",
                      "request_id": "5b1f0c3e2d6a4b7f8e9d0c1b2a394857"
                    }
                  },
                  "bad-limit": {
                    "summary": "A limit out of range",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "limit \"0\" must be an integer from 1 to 1000",
                      "field": "limit",
                      "request_id": "0e9cd86c0d1848696c557aee1c54b3a7"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "description": "`Host` is not a name dsond answers to. Codes: `misdirected-host`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 421
                        },
                        "code": {
                          "enum": ["misdirected-host"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "foreign-host": {
                    "summary": "A page's own name, pointed at the loopback address (DNS rebinding)",
                    "value": {
                      "type": "/problems/misdirected-host",
                      "title": "Misdirected Request",
                      "status": 421,
                      "code": "misdirected-host",
                      "detail": "dsond does not answer to the name \"rebind.evil.example\" (Host); it answers to its --listen address, localhost and loopback addresses, and the names given with --allowed-host",
                      "request_id": "3f5e7a9b1c3d4e6f8a0b2c4d6e8f0a1b"
                    }
                  }
                }
              }
            }
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "post": {
        "operationId": "postFile",
        "summary": "Store a file at the path its asset_info.id names",
        "description": "The same as PUT /v1/files/{path}, with the content path taken from the document's `asset_info.id` (which real files sometimes get wrong: prefer PUT when you know the path).",
        "tags": ["files"],
        "parameters": [
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          },
          {
            "$ref": "#/components/parameters/Origin"
          },
          {
            "$ref": "#/components/parameters/ContentEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "replaced, or the same bytes again (`status`)",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/IngestResult"
                },
                "examples": {
                  "demo-figure": {
                    "summary": "The demo figure again (already in the cache: unchanged)",
                    "value": {
                      "uri": "/data/dsond/Demo/DemoFigure.dsf",
                      "path": "/data/dsond/Demo/DemoFigure.dsf",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "bytes": 54519,
                      "status": "unchanged",
                      "nodes": 22,
                      "modifiers": 0,
                      "formulas": 0,
                      "unresolved": []
                    }
                  }
                }
              }
            }
          },
          "201": {
            "description": "created",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Location": {
                "$ref": "#/components/headers/Location"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/IngestResult"
                },
                "examples": {
                  "new-morph": {
                    "summary": "A dial that tilts the demo figure's left hand",
                    "value": {
                      "uri": "/data/dsond/Demo/Hand%20Dial.dsf",
                      "path": "/data/dsond/Demo/Hand Dial.dsf",
                      "sha256": "10c9fc3034f9109de31208fdeb7600b21a94a4487014a026eb14f4ad25271117",
                      "bytes": 455,
                      "status": "created",
                      "nodes": 0,
                      "modifiers": 1,
                      "formulas": 1,
                      "unresolved": []
                    }
                  }
                }
              }
            }
          },
          "400": {
            "description": "The body does not decode, or its path, or a reference in it once percent-decoded, is refused. Codes: `invalid-json`, `json-too-deep`, `truncated-body`, `corrupt-body`, `inflate-failed`, `unsupported-encoding`, `empty-body`, `invalid-path`, `path-escape`, `invalid-uri`, `missing-asset-id`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-json", "json-too-deep", "truncated-body", "corrupt-body", "inflate-failed", "unsupported-encoding", "empty-body", "invalid-path", "path-escape", "invalid-uri", "missing-asset-id", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "no-asset-id": {
                    "summary": "A document without asset_info.id",
                    "value": {
                      "type": "/problems/missing-asset-id",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "missing-asset-id",
                      "detail": "the document has no asset_info.id; PUT it to /v1/files/{content path} instead",
                      "field": "/asset_info/id",
                      "request_id": "034fd83360df1f7444c768a689b215bb"
                    }
                  },
                  "host-path-id": {
                    "summary": "An asset_info.id that is a host path",
                    "value": {
                      "type": "/problems/path-escape",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "path-escape",
                      "detail": "'/C:/Users/me/Documents/DAZ 3D/Studio/My Library/data/Hat.dsf' is an absolute host path, not a path relative to a content root",
                      "field": "/asset_info/id",
                      "request_id": "6a4617e04f36f155e420746eb73af1ce"
                    }
                  }
                }
              }
            }
          },
          "401": {
            "description": "The server has a token (--token-file) and the request has no `Authorization: Bearer` header. Codes: `unauthorized`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "WWW-Authenticate": {
                "$ref": "#/components/headers/WWW-Authenticate"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 401
                        },
                        "code": {
                          "enum": ["unauthorized"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "403": {
            "description": "The bearer token is not the server's, or the request carries an Origin that is neither a --cors-origin nor dsond's own. Codes: `forbidden`, `origin-not-allowed`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 403
                        },
                        "code": {
                          "enum": ["forbidden", "origin-not-allowed"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "405": {
            "description": "The server was started --read-only (or --follow): it never writes its cache; write to the writer. `Allow` lists the methods the path still takes (none for POST /v1/bundles, which then has no Allow header). Codes: `read-only`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Allow": {
                "description": "the methods the path takes that do not write",
                "schema": {
                  "type": "string"
                }
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 405
                        },
                        "code": {
                          "enum": [
                            "read-only"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "413": {
            "description": "Past a limit. Codes: `body-too-large`, `inflated-too-large`, `too-many-json-values` (with `offset`, the first value past the limit, and `limit_values`), `parse-too-large` (with `limit_bytes`), `too-many-nodes`, `too-many-formulas`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 413
                        },
                        "code": {
                          "enum": ["body-too-large", "inflated-too-large", "too-many-json-values", "parse-too-large", "too-many-nodes", "too-many-formulas"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "414": {
            "description": "The path of the upload (its asset_info.id) is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "415": {
            "$ref": "#/components/responses/UnsupportedMediaType"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "422": {
            "description": "Not a valid DSON document. Codes: `not-dson`, `node-missing-id`, `duplicate-node-id`, `parent-cycle`, `unknown-parent`, `invalid-reference`, `invalid-field-type`, `invalid-channel`, `unknown-rotation-order`, `invalid-instance`, `invalid-animation`, `conform-cycle`, `modifier-missing-id`, `duplicate-modifier-id`, `invalid-formula`, `invalid-formula-url`, `unknown-formula-operation`, `invalid-formula-push`, `formula-stack-underflow`, `formula-stack-result`, `invalid-formula-spline`, `formula-too-long`, `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 422
                        },
                        "code": {
                          "enum": ["not-dson", "node-missing-id", "duplicate-node-id", "parent-cycle", "unknown-parent", "invalid-reference", "invalid-field-type", "invalid-channel", "unknown-rotation-order", "invalid-instance", "invalid-animation", "conform-cycle", "modifier-missing-id", "duplicate-modifier-id", "invalid-formula", "invalid-formula-url", "unknown-formula-operation", "invalid-formula-push", "formula-stack-underflow", "formula-stack-result", "invalid-formula-spline", "formula-too-long", "path-too-long"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "bad-formula": {
                    "summary": "A formula whose mult finds one number on the stack",
                    "value": {
                      "type": "/problems/formula-stack-underflow",
                      "title": "Unprocessable Content",
                      "status": 422,
                      "code": "formula-stack-underflow",
                      "detail": "/modifier_library/0/formulas/0/operations/1: mult pops 2 numbers but the stack holds 1",
                      "field": "/modifier_library/0/formulas/0/operations/1",
                      "request_id": "261b652a0f2e6e3621b8fd63570f6f4c"
                    }
                  }
                }
              }
            }
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "507": {
            "description": "The disk under the cache is full: nothing of the write was stored. Delete files (DELETE works on a full disk) or free space on the disk, then retry; GET /readyz answers 503 `insufficient-storage` until space is back. Codes: `insufficient-storage`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 507
                        },
                        "code": {
                          "enum": ["insufficient-storage"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        },
        "security": [
          {
            "bearerToken": []
          }
        ],
        "requestBody": {
          "required": true,
          "description": "The file's bytes: gzip (starts 1f 8b), zlib or plain UTF-8 JSON, told apart by the bytes, never by Content-Type or the extension.",
          "content": {
            "application/octet-stream": {
              "schema": {
                "type": "string",
                "contentMediaType": "application/octet-stream",
                "description": "gzip, zlib or plain JSON bytes"
              },
              "examples": {
                "demo-figure": {
                  "summary": "The demo figure again (already in the cache: unchanged)",
                  "externalValue": "../deploy/demo/DemoFigure.dsf"
                }
              }
            },
            "application/json": {
              "schema": {
                "$ref": "#/components/schemas/DsonDocument"
              },
              "examples": {
                "no-asset-id": {
                  "summary": "A document without asset_info.id",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "type": "prop"
                    },
                    "node_library": []
                  }
                },
                "host-path-id": {
                  "summary": "An asset_info.id that is a host path",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/C:/Users/me/Documents/DAZ 3D/Studio/My Library/data/Hat.dsf"
                    },
                    "node_library": []
                  }
                },
                "new-morph": {
                  "summary": "A dial that tilts the demo figure's left hand",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/data/dsond/Demo/Hand Dial.dsf",
                      "type": "modifier"
                    },
                    "modifier_library": [
                      {
                        "id": "HandTilt",
                        "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                        "channel": {
                          "id": "value",
                          "type": "float",
                          "value": 0,
                          "min": 0,
                          "max": 1,
                          "clamped": true
                        },
                        "formulas": [
                          {
                            "output": "l_hand:/data/dsond/Demo/DemoFigure.dsf#l_hand?rotation/x",
                            "operations": [
                              {
                                "op": "push",
                                "url": "DemoFigure:#HandTilt?value"
                              },
                              {
                                "op": "push",
                                "val": 30
                              },
                              {
                                "op": "mult"
                              }
                            ]
                          }
                        ]
                      }
                    ]
                  }
                },
                "bad-formula": {
                  "summary": "A formula whose mult finds one number on the stack",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/data/dsond/Demo/Broken Morph.dsf"
                    },
                    "modifier_library": [
                      {
                        "id": "Broken",
                        "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                        "channel": {
                          "id": "value",
                          "type": "float",
                          "value": 0
                        },
                        "formulas": [
                          {
                            "output": "l_hand:/data/dsond/Demo/DemoFigure.dsf#l_hand?rotation/x",
                            "operations": [
                              {
                                "op": "push",
                                "val": 20
                              },
                              {
                                "op": "mult"
                              }
                            ]
                          }
                        ]
                      }
                    ]
                  }
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsV1Files",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/files/{path}": {
      "get": {
        "operationId": "getFile",
        "summary": "A file's metadata and unresolved references",
        "description": "",
        "tags": ["files"],
        "parameters": [
          {
            "name": "path",
            "in": "path",
            "required": true,
            "description": "The content path without its leading `/` (`data/dsond/Demo/DemoFigure.dsf`). It spans segments: `/` goes as is (or as `%2F`); other reserved characters are percent-encoded (`Copy%20of%20Demo.dsf`, `Jacket%20%231.dsf`). Matched case-insensitively.",
            "schema": {
              "type": "string"
            },
            "x-dsond-spans-segments": true,
            "examples": {
              "demo-file": {
                "summary": "The demo figure",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              },
              "missing-file": {
                "summary": "A file that is not in the cache",
                "value": "data/dsond/Demo/Nothing Here.dsf"
              }
            }
          },
          {
            "$ref": "#/components/parameters/IfNoneMatch"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "the file",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/FileDetail"
                },
                "examples": {
                  "demo-file": {
                    "summary": "The demo figure",
                    "value": {
                      "uri": "/data/dsond/Demo/DemoFigure.dsf",
                      "path": "/data/dsond/Demo/DemoFigure.dsf",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "bytes": 54519,
                      "inflated_bytes": 54519,
                      "encoding": "plain",
                      "file_version": "0.6.0.0",
                      "asset_id": "/data/dsond/Demo/DemoFigure.dsf",
                      "asset_type": "figure",
                      "nodes": 22,
                      "modifiers": 0,
                      "formulas": 0,
                      "generation": 1,
                      "ingested_at": "2026-12-14T04:44:07.571Z",
                      "unresolved": [],
                      "unresolved_truncated": false
                    }
                  }
                }
              }
            }
          },
          "304": {
            "description": "the answer has the ETag given in If-None-Match; no body",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            }
          },
          "400": {
            "description": "A refused content path. Codes: `invalid-path`, `path-escape`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-path", "path-escape", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "404": {
            "description": "No such file. Codes: `file-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "missing-file": {
                    "summary": "A file that is not in the cache",
                    "value": {
                      "type": "/problems/file-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "file-not-found",
                      "detail": "no file /data/dsond/Demo/Nothing Here.dsf in the cache",
                      "request_id": "b35afd019265a927fc0d8c38ea987fbd"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "414": {
            "description": "The content path is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "put": {
        "operationId": "putFile",
        "summary": "Store a file at a content path",
        "description": "One ingest is one transaction: a new version replaces the old one whole, a failure leaves the cache as it was, the same bytes again change nothing. References to nodes not in the cache are listed in `unresolved`, not refused; they resolve when their target arrives (an upload, a scan, or an on-demand load from a content root).",
        "tags": ["files"],
        "parameters": [
          {
            "name": "path",
            "in": "path",
            "required": true,
            "description": "The content path without its leading `/` (`data/dsond/Demo/DemoFigure.dsf`). It spans segments: `/` goes as is (or as `%2F`); other reserved characters are percent-encoded (`Copy%20of%20Demo.dsf`, `Jacket%20%231.dsf`). Matched case-insensitively.",
            "schema": {
              "type": "string"
            },
            "x-dsond-spans-segments": true,
            "examples": {
              "new-prop": {
                "summary": "A hat parented to the demo figure's head",
                "value": "data/dsond/Demo/Hat.dsf"
              },
              "dangling-parent": {
                "summary": "A prop whose parent is in a file the cache does not have yet",
                "value": "data/dsond/Props/Wand.dsf"
              },
              "same-bytes": {
                "summary": "The demo figure at its own path (unchanged)",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              },
              "copy": {
                "summary": "The demo figure at another path",
                "value": "data/dsond/Demo/Copy of Demo.dsf"
              },
              "truncated-json": {
                "summary": "JSON that stops in the middle",
                "value": "data/dsond/Demo/Broken.dsf"
              },
              "not-dson": {
                "summary": "JSON that is not DSON",
                "value": "data/dsond/Demo/Hello.dsf"
              },
              "duplicate-id": {
                "summary": "Two nodes with one id",
                "value": "data/dsond/Demo/Twins.dsf"
              },
              "escape": {
                "summary": "A path that leaves the content root (sent as is: a client that removes dot segments sends another path)",
                "value": "data/../../etc/passwd.dsf"
              },
              "new-morph": {
                "summary": "A dial that tilts the demo figure's left hand",
                "value": "data/dsond/Demo/Hand Dial.dsf"
              },
              "bad-formula": {
                "summary": "A formula whose mult finds one number on the stack",
                "value": "data/dsond/Demo/Broken Morph.dsf"
              },
              "stale-tag": {
                "summary": "The demo figure, written over only if it is still an older version",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              },
              "exists": {
                "summary": "The demo figure, created only if it is not there",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              },
              "create-only": {
                "summary": "A new file, created only if it is not there",
                "value": "data/dsond/Demo/Only Once.dsf"
              },
              "matching-tag": {
                "summary": "The demo figure, written over if it is the version named",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              }
            }
          },
          {
            "name": "If-Match",
            "in": "header",
            "required": false,
            "description": "write only if the stored file is this version: its sha256 quoted (what writes answer in ETag, `sha256` in its metadata), or an ETag of GET /v1/files/{path} in any coding; `*`: only if a file is there. Compared strongly (a W/ tag never matches). Else 412",
            "schema": {
              "type": "string"
            },
            "examples": {
              "stale-tag": {
                "value": "\"4f1d0000000000000000000000000000000000000000000000000000000000aa\""
              },
              "matching-tag": {
                "value": "\"ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720\""
              }
            }
          },
          {
            "name": "If-None-Match",
            "in": "header",
            "required": false,
            "description": "`*`: write only if no file is there (create-only); a list of tags: only if the stored file is none of them (weakly compared). Else 412",
            "schema": {
              "type": "string"
            },
            "examples": {
              "exists": {
                "value": "*"
              },
              "create-only": {
                "value": "*"
              }
            }
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          },
          {
            "$ref": "#/components/parameters/Origin"
          },
          {
            "$ref": "#/components/parameters/ContentEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "replaced, or the same bytes again (`status`)",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/IngestResult"
                },
                "examples": {
                  "same-bytes": {
                    "summary": "The demo figure at its own path (unchanged)",
                    "value": {
                      "uri": "/data/dsond/Demo/DemoFigure.dsf",
                      "path": "/data/dsond/Demo/DemoFigure.dsf",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "bytes": 54519,
                      "status": "unchanged",
                      "nodes": 22,
                      "modifiers": 0,
                      "formulas": 0,
                      "unresolved": []
                    }
                  },
                  "matching-tag": {
                    "summary": "The demo figure, written over if it is the version named (it is: unchanged)",
                    "value": {
                      "uri": "/data/dsond/Demo/DemoFigure.dsf",
                      "path": "/data/dsond/Demo/DemoFigure.dsf",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "bytes": 54519,
                      "status": "unchanged",
                      "nodes": 22,
                      "modifiers": 0,
                      "formulas": 0,
                      "unresolved": []
                    }
                  }
                }
              }
            }
          },
          "201": {
            "description": "created",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Location": {
                "$ref": "#/components/headers/Location"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/IngestResult"
                },
                "examples": {
                  "new-prop": {
                    "summary": "A hat parented to the demo figure's head",
                    "value": {
                      "uri": "/data/dsond/Demo/Hat.dsf",
                      "path": "/data/dsond/Demo/Hat.dsf",
                      "sha256": "d6b2b968d4d510f2b6866dcaf9d3e6643f207bef8255f58bf528d70ef287db90",
                      "bytes": 318,
                      "status": "created",
                      "nodes": 1,
                      "modifiers": 0,
                      "formulas": 0,
                      "unresolved": []
                    }
                  },
                  "dangling-parent": {
                    "summary": "A prop whose parent is in a file the cache does not have yet",
                    "value": {
                      "uri": "/data/dsond/Props/Wand.dsf",
                      "path": "/data/dsond/Props/Wand.dsf",
                      "sha256": "42a0fda52139ffd8b8501fd674c6d1a988be46d04110546e4e9b695417004439",
                      "bytes": 216,
                      "status": "created",
                      "nodes": 1,
                      "modifiers": 0,
                      "formulas": 0,
                      "unresolved": [
                        {
                          "from": "/data/dsond/Props/Wand.dsf#wand",
                          "field": "parent",
                          "target": "/data/dsond/Props/Missing%20Hand.dsf#grip",
                          "target_uri": "/data/dsond/Props/Missing%20Hand.dsf#grip"
                        }
                      ]
                    }
                  },
                  "copy": {
                    "summary": "The demo figure at another path",
                    "value": {
                      "uri": "/data/dsond/Demo/Copy%20of%20Demo.dsf",
                      "path": "/data/dsond/Demo/Copy of Demo.dsf",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "bytes": 54519,
                      "status": "created",
                      "nodes": 22,
                      "modifiers": 0,
                      "formulas": 0,
                      "unresolved": []
                    }
                  },
                  "new-morph": {
                    "summary": "A dial that tilts the demo figure's left hand",
                    "value": {
                      "uri": "/data/dsond/Demo/Hand%20Dial.dsf",
                      "path": "/data/dsond/Demo/Hand Dial.dsf",
                      "sha256": "10c9fc3034f9109de31208fdeb7600b21a94a4487014a026eb14f4ad25271117",
                      "bytes": 455,
                      "status": "created",
                      "nodes": 0,
                      "modifiers": 1,
                      "formulas": 1,
                      "unresolved": []
                    }
                  },
                  "create-only": {
                    "summary": "A new file, created only if it is not there",
                    "value": {
                      "uri": "/data/dsond/Demo/Only%20Once.dsf",
                      "path": "/data/dsond/Demo/Only Once.dsf",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "bytes": 54519,
                      "status": "created",
                      "nodes": 22,
                      "modifiers": 0,
                      "formulas": 0,
                      "unresolved": []
                    }
                  }
                }
              }
            }
          },
          "400": {
            "description": "The body does not decode, or the path, or a reference in it once percent-decoded, is refused. Codes: `invalid-json`, `json-too-deep`, `truncated-body`, `corrupt-body`, `inflate-failed`, `unsupported-encoding`, `empty-body`, `invalid-path`, `path-escape`, `invalid-uri`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-json", "json-too-deep", "truncated-body", "corrupt-body", "inflate-failed", "unsupported-encoding", "empty-body", "invalid-path", "path-escape", "invalid-uri", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "truncated-json": {
                    "summary": "JSON that stops in the middle",
                    "value": {
                      "type": "/problems/invalid-json",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-json",
                      "detail": "invalid JSON at byte 42 (line 1, column 42): unexpected token near end of file",
                      "offset": 42,
                      "line": 1,
                      "column": 42,
                      "request_id": "f3d024e22f85fb68ea789effcd4ffd16"
                    }
                  },
                  "escape": {
                    "summary": "A path that leaves the content root (sent as is: a client that removes dot segments sends another path)",
                    "value": {
                      "type": "/problems/path-escape",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "path-escape",
                      "detail": "content path '/data/../../etc/passwd.dsf' has a '..' segment; content paths cannot leave the root",
                      "field": "/data/../../etc/passwd.dsf",
                      "request_id": "d6c958feffb244289b4826a3d1d37e74"
                    }
                  }
                }
              }
            }
          },
          "401": {
            "description": "The server has a token (--token-file) and the request has no `Authorization: Bearer` header. Codes: `unauthorized`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "WWW-Authenticate": {
                "$ref": "#/components/headers/WWW-Authenticate"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 401
                        },
                        "code": {
                          "enum": ["unauthorized"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "403": {
            "description": "The bearer token is not the server's, or the request carries an Origin that is neither a --cors-origin nor dsond's own. Codes: `forbidden`, `origin-not-allowed`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 403
                        },
                        "code": {
                          "enum": ["forbidden", "origin-not-allowed"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "405": {
            "description": "The server was started --read-only (or --follow): it never writes its cache; write to the writer. `Allow` lists the methods the path still takes (none for POST /v1/bundles, which then has no Allow header). Codes: `read-only`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Allow": {
                "description": "the methods the path takes that do not write",
                "schema": {
                  "type": "string"
                }
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 405
                        },
                        "code": {
                          "enum": [
                            "read-only"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "412": {
            "description": "If-Match or If-None-Match does not hold for the file stored now (`field` names the header, `sha256` is the stored file's or null); nothing changed. A condition that fails already when the request's headers arrive is answered before its body is read (with `Expect: 100-continue`, none of it is sent). Codes: `precondition-failed`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 412
                        },
                        "code": {
                          "enum": ["precondition-failed"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "stale-tag": {
                    "summary": "The demo figure, written over only if it is still an older version",
                    "value": {
                      "type": "/problems/precondition-failed",
                      "title": "Precondition Failed",
                      "status": 412,
                      "code": "precondition-failed",
                      "detail": "If-Match \"4f1d0000000000000000000000000000000000000000000000000000000000aa\": the file at /data/dsond/Demo/DemoFigure.dsf is another version now (sha256 ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720)",
                      "field": "If-Match",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "request_id": "0c2b9a4d6e8f4a1b3c5d7e9f1a3b5c7d"
                    }
                  },
                  "exists": {
                    "summary": "The demo figure, created only if it is not there",
                    "value": {
                      "type": "/problems/precondition-failed",
                      "title": "Precondition Failed",
                      "status": 412,
                      "code": "precondition-failed",
                      "detail": "If-None-Match *: the file at /data/dsond/Demo/DemoFigure.dsf exists (sha256 ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720)",
                      "field": "If-None-Match",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "request_id": "1d3c5e7f9a1b4c2d6e8f0a2b4c6d8e0f"
                    }
                  }
                }
              }
            }
          },
          "413": {
            "description": "Past a limit. Codes: `body-too-large`, `inflated-too-large`, `too-many-json-values` (with `offset`, the first value past the limit, and `limit_values`), `parse-too-large` (with `limit_bytes`), `too-many-nodes`, `too-many-formulas`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 413
                        },
                        "code": {
                          "enum": ["body-too-large", "inflated-too-large", "too-many-json-values", "parse-too-large", "too-many-nodes", "too-many-formulas"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "414": {
            "description": "The content path is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "415": {
            "$ref": "#/components/responses/UnsupportedMediaType"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "422": {
            "description": "Not a valid DSON document. Codes: `not-dson`, `node-missing-id`, `duplicate-node-id`, `parent-cycle`, `unknown-parent`, `invalid-reference`, `invalid-field-type`, `invalid-channel`, `unknown-rotation-order`, `invalid-instance`, `invalid-animation`, `conform-cycle`, `modifier-missing-id`, `duplicate-modifier-id`, `invalid-formula`, `invalid-formula-url`, `unknown-formula-operation`, `invalid-formula-push`, `formula-stack-underflow`, `formula-stack-result`, `invalid-formula-spline`, `formula-too-long`, `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 422
                        },
                        "code": {
                          "enum": ["not-dson", "node-missing-id", "duplicate-node-id", "parent-cycle", "unknown-parent", "invalid-reference", "invalid-field-type", "invalid-channel", "unknown-rotation-order", "invalid-instance", "invalid-animation", "conform-cycle", "modifier-missing-id", "duplicate-modifier-id", "invalid-formula", "invalid-formula-url", "unknown-formula-operation", "invalid-formula-push", "formula-stack-underflow", "formula-stack-result", "invalid-formula-spline", "formula-too-long", "path-too-long"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "not-dson": {
                    "summary": "JSON that is not DSON",
                    "value": {
                      "type": "/problems/not-dson",
                      "title": "Unprocessable Content",
                      "status": 422,
                      "code": "not-dson",
                      "detail": "not a DSON document: there is no \"file_version\"",
                      "request_id": "8a64225661d675635d8a12d2c0fdb961"
                    }
                  },
                  "duplicate-id": {
                    "summary": "Two nodes with one id",
                    "value": {
                      "type": "/problems/duplicate-node-id",
                      "title": "Unprocessable Content",
                      "status": 422,
                      "code": "duplicate-node-id",
                      "detail": "node id \"a\" at /node_library/1 is already used at /node_library/0",
                      "field": "/node_library/1/id",
                      "request_id": "e8c5508edf7dc88140ecdc3c9fa8afc3"
                    }
                  },
                  "bad-formula": {
                    "summary": "A formula whose mult finds one number on the stack",
                    "value": {
                      "type": "/problems/formula-stack-underflow",
                      "title": "Unprocessable Content",
                      "status": 422,
                      "code": "formula-stack-underflow",
                      "detail": "/modifier_library/0/formulas/0/operations/1: mult pops 2 numbers but the stack holds 1",
                      "field": "/modifier_library/0/formulas/0/operations/1",
                      "request_id": "261b652a0f2e6e3621b8fd63570f6f4c"
                    }
                  }
                }
              }
            }
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "507": {
            "description": "The disk under the cache is full: nothing of the write was stored. Delete files (DELETE works on a full disk) or free space on the disk, then retry; GET /readyz answers 503 `insufficient-storage` until space is back. Codes: `insufficient-storage`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 507
                        },
                        "code": {
                          "enum": ["insufficient-storage"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        },
        "requestBody": {
          "required": true,
          "description": "The file's bytes: gzip (starts 1f 8b), zlib or plain UTF-8 JSON, told apart by the bytes, never by Content-Type or the extension.",
          "content": {
            "application/octet-stream": {
              "schema": {
                "type": "string",
                "contentMediaType": "application/octet-stream",
                "description": "gzip, zlib or plain JSON bytes"
              },
              "examples": {
                "same-bytes": {
                  "summary": "The demo figure at its own path (unchanged)",
                  "externalValue": "../deploy/demo/DemoFigure.dsf"
                },
                "copy": {
                  "summary": "The demo figure at another path",
                  "externalValue": "../deploy/demo/DemoFigure.dsf"
                },
                "truncated-json": {
                  "summary": "JSON that stops in the middle",
                  "value": "{\"file_version\": \"0.6.0.0\", \"asset_info\": "
                },
                "stale-tag": {
                  "summary": "The demo figure",
                  "externalValue": "../deploy/demo/DemoFigure.dsf"
                },
                "exists": {
                  "summary": "The demo figure",
                  "externalValue": "../deploy/demo/DemoFigure.dsf"
                },
                "create-only": {
                  "summary": "The demo figure",
                  "externalValue": "../deploy/demo/DemoFigure.dsf"
                },
                "matching-tag": {
                  "summary": "The demo figure",
                  "externalValue": "../deploy/demo/DemoFigure.dsf"
                }
              }
            },
            "application/json": {
              "schema": {
                "$ref": "#/components/schemas/DsonDocument"
              },
              "examples": {
                "new-prop": {
                  "summary": "A hat parented to the demo figure's head",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/data/dsond/Demo/Hat.dsf",
                      "type": "prop"
                    },
                    "node_library": [
                      {
                        "id": "hat",
                        "name": "hat",
                        "type": "prop",
                        "label": "Hat",
                        "parent": "/data/dsond/Demo/DemoFigure.dsf#head",
                        "center_point": [
                          {
                            "id": "x",
                            "value": 0
                          },
                          {
                            "id": "y",
                            "value": 172
                          },
                          {
                            "id": "z",
                            "value": 0
                          }
                        ]
                      }
                    ]
                  }
                },
                "dangling-parent": {
                  "summary": "A prop whose parent is in a file the cache does not have yet",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/data/dsond/Props/Wand.dsf",
                      "type": "prop"
                    },
                    "node_library": [
                      {
                        "id": "wand",
                        "name": "wand",
                        "type": "prop",
                        "parent": "/data/dsond/Props/Missing%20Hand.dsf#grip"
                      }
                    ]
                  }
                },
                "not-dson": {
                  "summary": "JSON that is not DSON",
                  "value": {
                    "hello": "world"
                  }
                },
                "duplicate-id": {
                  "summary": "Two nodes with one id",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/data/dsond/Demo/Twins.dsf"
                    },
                    "node_library": [
                      {
                        "id": "a",
                        "type": "bone"
                      },
                      {
                        "id": "a",
                        "type": "bone"
                      }
                    ]
                  }
                },
                "escape": {
                  "summary": "A path that leaves the content root (sent as is: a client that removes dot segments sends another path)",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/data/dsond/Demo/Hat.dsf",
                      "type": "prop"
                    },
                    "node_library": [
                      {
                        "id": "hat",
                        "name": "hat",
                        "type": "prop",
                        "label": "Hat",
                        "parent": "/data/dsond/Demo/DemoFigure.dsf#head",
                        "center_point": [
                          {
                            "id": "x",
                            "value": 0
                          },
                          {
                            "id": "y",
                            "value": 172
                          },
                          {
                            "id": "z",
                            "value": 0
                          }
                        ]
                      }
                    ]
                  }
                },
                "new-morph": {
                  "summary": "A dial that tilts the demo figure's left hand",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/data/dsond/Demo/Hand Dial.dsf",
                      "type": "modifier"
                    },
                    "modifier_library": [
                      {
                        "id": "HandTilt",
                        "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                        "channel": {
                          "id": "value",
                          "type": "float",
                          "value": 0,
                          "min": 0,
                          "max": 1,
                          "clamped": true
                        },
                        "formulas": [
                          {
                            "output": "l_hand:/data/dsond/Demo/DemoFigure.dsf#l_hand?rotation/x",
                            "operations": [
                              {
                                "op": "push",
                                "url": "DemoFigure:#HandTilt?value"
                              },
                              {
                                "op": "push",
                                "val": 30
                              },
                              {
                                "op": "mult"
                              }
                            ]
                          }
                        ]
                      }
                    ]
                  }
                },
                "bad-formula": {
                  "summary": "A formula whose mult finds one number on the stack",
                  "value": {
                    "file_version": "0.6.0.0",
                    "asset_info": {
                      "id": "/data/dsond/Demo/Broken Morph.dsf"
                    },
                    "modifier_library": [
                      {
                        "id": "Broken",
                        "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                        "channel": {
                          "id": "value",
                          "type": "float",
                          "value": 0
                        },
                        "formulas": [
                          {
                            "output": "l_hand:/data/dsond/Demo/DemoFigure.dsf#l_hand?rotation/x",
                            "operations": [
                              {
                                "op": "push",
                                "val": 20
                              },
                              {
                                "op": "mult"
                              }
                            ]
                          }
                        ]
                      }
                    ]
                  }
                }
              }
            }
          }
        },
        "security": [
          {
            "bearerToken": []
          }
        ]
      },
      "delete": {
        "operationId": "deleteFile",
        "summary": "Remove a file and everything of it",
        "description": "References from other files to its nodes become unresolved again.",
        "tags": ["files"],
        "parameters": [
          {
            "name": "path",
            "in": "path",
            "required": true,
            "description": "The content path without its leading `/` (`data/dsond/Demo/DemoFigure.dsf`). It spans segments: `/` goes as is (or as `%2F`); other reserved characters are percent-encoded (`Copy%20of%20Demo.dsf`, `Jacket%20%231.dsf`). Matched case-insensitively.",
            "schema": {
              "type": "string"
            },
            "x-dsond-spans-segments": true,
            "examples": {
              "delete-demo": {
                "summary": "Remove the demo figure",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              },
              "missing-file": {
                "summary": "A file that is not in the cache",
                "value": "data/dsond/Demo/Nothing Here.dsf"
              },
              "stale-delete": {
                "summary": "The demo figure, deleted only if it is an older version",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              }
            }
          },
          {
            "name": "If-Match",
            "in": "header",
            "required": false,
            "description": "write only if the stored file is this version: its sha256 quoted (what writes answer in ETag, `sha256` in its metadata), or an ETag of GET /v1/files/{path} in any coding; `*`: only if a file is there. Compared strongly (a W/ tag never matches). Else 412",
            "schema": {
              "type": "string"
            },
            "examples": {
              "stale-delete": {
                "value": "\"4f1d0000000000000000000000000000000000000000000000000000000000aa\""
              }
            }
          },
          {
            "name": "If-None-Match",
            "in": "header",
            "required": false,
            "description": "`*`: write only if no file is there (create-only); a list of tags: only if the stored file is none of them (weakly compared). Else 412",
            "schema": {
              "type": "string"
            }
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          },
          {
            "$ref": "#/components/parameters/Origin"
          }
        ],
        "responses": {
          "200": {
            "description": "deleted",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/DeleteResult"
                },
                "examples": {
                  "delete-demo": {
                    "summary": "Remove the demo figure",
                    "value": {
                      "uri": "/data/dsond/Demo/DemoFigure.dsf",
                      "path": "/data/dsond/Demo/DemoFigure.dsf",
                      "status": "deleted",
                      "nodes": 22
                    }
                  }
                }
              }
            }
          },
          "400": {
            "description": "A refused content path. Codes: `invalid-path`, `path-escape`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-path", "path-escape", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "401": {
            "description": "The server has a token (--token-file) and the request has no `Authorization: Bearer` header. Codes: `unauthorized`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "WWW-Authenticate": {
                "$ref": "#/components/headers/WWW-Authenticate"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 401
                        },
                        "code": {
                          "enum": ["unauthorized"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "403": {
            "description": "The bearer token is not the server's, or the request carries an Origin that is neither a --cors-origin nor dsond's own. Codes: `forbidden`, `origin-not-allowed`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 403
                        },
                        "code": {
                          "enum": ["forbidden", "origin-not-allowed"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "405": {
            "description": "The server was started --read-only (or --follow): it never writes its cache; write to the writer. `Allow` lists the methods the path still takes (none for POST /v1/bundles, which then has no Allow header). Codes: `read-only`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Allow": {
                "description": "the methods the path takes that do not write",
                "schema": {
                  "type": "string"
                }
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 405
                        },
                        "code": {
                          "enum": [
                            "read-only"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "404": {
            "description": "No such file. Codes: `file-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "missing-file": {
                    "summary": "A file that is not in the cache",
                    "value": {
                      "type": "/problems/file-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "file-not-found",
                      "detail": "no file /data/dsond/Demo/Nothing Here.dsf in the cache",
                      "request_id": "ddd90ca2d9c8ab8127db5c43b61cddc5"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "412": {
            "description": "If-Match or If-None-Match does not hold for the file stored now (`field` names the header, `sha256` is the stored file's or null); nothing changed. Codes: `precondition-failed`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 412
                        },
                        "code": {
                          "enum": ["precondition-failed"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "stale-delete": {
                    "summary": "The demo figure, deleted only if it is an older version",
                    "value": {
                      "type": "/problems/precondition-failed",
                      "title": "Precondition Failed",
                      "status": 412,
                      "code": "precondition-failed",
                      "detail": "If-Match \"4f1d0000000000000000000000000000000000000000000000000000000000aa\": the file at /data/dsond/Demo/DemoFigure.dsf is another version now (sha256 ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720)",
                      "field": "If-Match",
                      "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                      "request_id": "2e4d6f8a0b2c4d6e8f0a2b4c6d8e0f1a"
                    }
                  }
                }
              }
            }
          },
          "414": {
            "description": "The content path is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "415": {
            "$ref": "#/components/responses/UnsupportedMediaType"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "507": {
            "description": "The disk under the cache is full: nothing of the write was stored. Delete files (DELETE works on a full disk) or free space on the disk, then retry; GET /readyz answers 503 `insufficient-storage` until space is back. Codes: `insufficient-storage`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 507
                        },
                        "code": {
                          "enum": ["insufficient-storage"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        },
        "security": [
          {
            "bearerToken": []
          }
        ]
      },
      "options": {
        "operationId": "optionsV1FilesPath",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "path",
            "in": "path",
            "required": true,
            "description": "as for the route's other methods",
            "schema": {
              "type": "string"
            },
            "x-dsond-spans-segments": true,
            "examples": {
              "foreign-origin": {
                "value": "data/dsond/Demo/DemoFigure.dsf"
              }
            }
          },
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/files/{path}/nodes": {
      "get": {
        "operationId": "listFileNodes",
        "summary": "A file's nodes, in file order: its definitions, then its scene instances",
        "description": "Served by the GET /v1/files/{path} route: a path ending in `/nodes` lists the nodes of the file before it (should no such file exist, the whole path is taken as a file's path). First the file's definitions (`node_library`, `kind` `definition`), then its scene instances (`scene.nodes`, `kind` `instance`), each part in file order: an instance has its id (what transform queries and channel keys name: `FILE.duf#DemoFigure-1`), name, label, type (its preview's), parent as written, the `definition` it instantiates and whether that is missing from the cache (`stand_in`). Cursors: a definition's ordinal (`12`), or `i` and an instance's (`i12`).",
        "tags": ["files"],
        "parameters": [
          {
            "name": "path",
            "in": "path",
            "required": true,
            "description": "The content path without its leading `/` (`data/dsond/Demo/DemoFigure.dsf`). It spans segments: `/` goes as is (or as `%2F`); other reserved characters are percent-encoded (`Copy%20of%20Demo.dsf`, `Jacket%20%231.dsf`). Matched case-insensitively.",
            "schema": {
              "type": "string"
            },
            "x-dsond-spans-segments": true,
            "examples": {
              "first-nodes": {
                "summary": "The demo figure's first three nodes",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              },
              "next-page": {
                "summary": "The page after the third node",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              },
              "missing-file": {
                "summary": "A file that is not in the cache",
                "value": "data/dsond/Demo/Nothing Here.dsf"
              },
              "bad-limit": {
                "summary": "A limit out of range",
                "value": "data/dsond/Demo/DemoFigure.dsf"
              },
              "scene-instances": {
                "summary": "The demo scene's first two instances",
                "value": "Scenes/dsond/DemoScene.duf"
              },
              "scene-next-page": {
                "summary": "The scene's instances after the second",
                "value": "Scenes/dsond/DemoScene.duf"
              }
            }
          },
          {
            "name": "limit",
            "in": "query",
            "required": false,
            "description": "page size, in decimal digits (no sign, no space)",
            "schema": {
              "type": "integer",
              "minimum": 1,
              "maximum": 1000,
              "default": 100
            },
            "examples": {
              "first-nodes": {
                "summary": "The demo figure's first three nodes",
                "value": 3
              },
              "next-page": {
                "summary": "The page after the third node",
                "value": 2
              },
              "bad-limit": {
                "summary": "A limit out of range",
                "value": 5000
              },
              "scene-instances": {
                "summary": "The demo scene's first two instances",
                "value": 2
              },
              "scene-next-page": {
                "summary": "The scene's instances after the second",
                "value": 1
              }
            }
          },
          {
            "name": "cursor",
            "in": "query",
            "required": false,
            "description": "the `next` of the previous page; absent or empty: the first page",
            "schema": {
              "type": "string"
            },
            "examples": {
              "next-page": {
                "summary": "The page after the third node",
                "value": "3"
              },
              "scene-next-page": {
                "summary": "The scene's instances after the second",
                "value": "i2"
              }
            }
          },
          {
            "$ref": "#/components/parameters/IfNoneMatch"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "a page of nodes",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/NodeList"
                },
                "examples": {
                  "scene-instances": {
                    "summary": "The demo scene's first two instances",
                    "value": {
                      "uri": "/Scenes/dsond/DemoScene.duf",
                      "path": "/Scenes/dsond/DemoScene.duf",
                      "nodes": [
                        {
                          "uri": "/Scenes/dsond/DemoScene.duf#DemoFigure-1",
                          "kind": "instance",
                          "id": "DemoFigure-1",
                          "name": "DemoFigure",
                          "label": "dsond Demo Figure",
                          "type": "figure",
                          "parent": null,
                          "definition": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "stand_in": false
                        },
                        {
                          "uri": "/Scenes/dsond/DemoScene.duf#hip-1",
                          "kind": "instance",
                          "id": "hip-1",
                          "name": "hip",
                          "label": "Hip",
                          "type": "bone",
                          "parent": "#DemoFigure-1",
                          "definition": "/data/dsond/Demo/DemoFigure.dsf#hip",
                          "stand_in": false
                        }
                      ],
                      "next": "i2"
                    }
                  },
                  "scene-next-page": {
                    "summary": "The scene's instances after the second",
                    "value": {
                      "uri": "/Scenes/dsond/DemoScene.duf",
                      "path": "/Scenes/dsond/DemoScene.duf",
                      "nodes": [
                        {
                          "uri": "/Scenes/dsond/DemoScene.duf#pelvis-1",
                          "kind": "instance",
                          "id": "pelvis-1",
                          "name": "pelvis",
                          "label": "Pelvis",
                          "type": "bone",
                          "parent": "#hip-1",
                          "definition": "/data/dsond/Demo/DemoFigure.dsf#pelvis",
                          "stand_in": false
                        }
                      ],
                      "next": "i3"
                    }
                  },
                  "first-nodes": {
                    "summary": "The demo figure's first three nodes",
                    "value": {
                      "uri": "/data/dsond/Demo/DemoFigure.dsf",
                      "path": "/data/dsond/Demo/DemoFigure.dsf",
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "kind": "definition",
                          "id": "DemoFigure",
                          "name": "DemoFigure",
                          "type": "figure",
                          "label": "dsond Demo Figure",
                          "parent": null
                        },
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#hip",
                          "kind": "definition",
                          "id": "hip",
                          "name": "hip",
                          "type": "bone",
                          "label": "Hip",
                          "parent": "#DemoFigure"
                        },
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#pelvis",
                          "kind": "definition",
                          "id": "pelvis",
                          "name": "pelvis",
                          "type": "bone",
                          "label": "Pelvis",
                          "parent": "#hip"
                        }
                      ],
                      "next": "3"
                    }
                  },
                  "next-page": {
                    "summary": "The page after the third node",
                    "value": {
                      "uri": "/data/dsond/Demo/DemoFigure.dsf",
                      "path": "/data/dsond/Demo/DemoFigure.dsf",
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#spine1",
                          "kind": "definition",
                          "id": "spine1",
                          "name": "spine1",
                          "type": "bone",
                          "label": "Abdomen Lower",
                          "parent": "#hip"
                        },
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#spine2",
                          "kind": "definition",
                          "id": "spine2",
                          "name": "spine2",
                          "type": "bone",
                          "label": "Abdomen Upper",
                          "parent": "#spine1"
                        }
                      ],
                      "next": "5"
                    }
                  }
                }
              }
            }
          },
          "304": {
            "description": "the answer has the ETag given in If-None-Match; no body",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            }
          },
          "400": {
            "description": "A bad `limit`, `cursor` or path. Codes: `invalid-parameter`, `invalid-path`, `path-escape`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-parameter", "invalid-path", "path-escape", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "bad-limit": {
                    "summary": "A limit out of range",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "limit \"5000\" must be an integer from 1 to 1000",
                      "field": "limit",
                      "request_id": "e7a7856b667a8980029f8f366cbeb89c"
                    }
                  }
                }
              }
            }
          },
          "404": {
            "description": "No such file. Codes: `file-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "missing-file": {
                    "summary": "A file that is not in the cache",
                    "value": {
                      "type": "/problems/file-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "file-not-found",
                      "detail": "no file /data/dsond/Demo/Nothing Here.dsf/nodes in the cache",
                      "request_id": "c35a2bf9d01adc7da159a3c69aeee816"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "414": {
            "description": "The content path is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsV1FilesPathNodes",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "path",
            "in": "path",
            "required": true,
            "description": "as for the route's other methods",
            "schema": {
              "type": "string"
            },
            "x-dsond-spans-segments": true,
            "examples": {
              "foreign-origin": {
                "value": "data/dsond/Demo/DemoFigure.dsf"
              }
            }
          },
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/files/{path}/modifiers": {
      "get": {
        "operationId": "listFileModifiers",
        "summary": "A file's modifiers, in file order",
        "description": "Served by the GET /v1/files/{path} route: a path ending in `/modifiers` lists the modifier_library of the file before it (should no such file exist, the whole path is taken as a file's path). Paged like the nodes.",
        "tags": ["files"],
        "parameters": [
          {
            "name": "path",
            "in": "path",
            "required": true,
            "description": "The content path without its leading `/` (`data/dsond/Demo/DemoFigure.dsf`). It spans segments: `/` goes as is (or as `%2F`); other reserved characters are percent-encoded (`Copy%20of%20Demo.dsf`, `Jacket%20%231.dsf`). Matched case-insensitively.",
            "schema": {
              "type": "string"
            },
            "x-dsond-spans-segments": true,
            "examples": {
              "first-modifiers": {
                "summary": "The demo morphs' first two modifiers",
                "value": "data/dsond/Demo/Morphs/DemoMorphs.dsf"
              },
              "next-page": {
                "summary": "The page after the second modifier",
                "value": "data/dsond/Demo/Morphs/DemoMorphs.dsf"
              },
              "missing-file": {
                "summary": "A file that is not in the cache",
                "value": "data/dsond/Demo/Nothing Here.dsf"
              },
              "bad-limit": {
                "summary": "A limit out of range",
                "value": "data/dsond/Demo/Morphs/DemoMorphs.dsf"
              }
            }
          },
          {
            "name": "limit",
            "in": "query",
            "required": false,
            "description": "page size, in decimal digits (no sign, no space)",
            "schema": {
              "type": "integer",
              "minimum": 1,
              "maximum": 1000,
              "default": 100
            },
            "examples": {
              "first-modifiers": {
                "summary": "The demo morphs' first two modifiers",
                "value": 2
              },
              "next-page": {
                "summary": "The page after the second modifier",
                "value": 2
              },
              "bad-limit": {
                "summary": "A limit out of range",
                "value": 5000
              }
            }
          },
          {
            "name": "cursor",
            "in": "query",
            "required": false,
            "description": "the `next` of the previous page; absent or empty: the first page",
            "schema": {
              "type": "string"
            },
            "examples": {
              "next-page": {
                "summary": "The page after the second modifier",
                "value": "2"
              }
            }
          },
          {
            "$ref": "#/components/parameters/IfNoneMatch"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "a page of modifiers",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/ModifierList"
                },
                "examples": {
                  "first-modifiers": {
                    "summary": "The demo morphs' first two modifiers",
                    "value": {
                      "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                      "path": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                      "modifiers": [
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms",
                          "id": "LongArms",
                          "name": "LongArms",
                          "label": "Long Arms",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "parent_uri": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "type": "float",
                          "region": "Arms",
                          "group": "/Actor/People/Shape",
                          "formula_count": 10
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#CTRLArmsUp",
                          "id": "CTRLArmsUp",
                          "name": "body_ctrl_ArmsUp",
                          "label": "Arms Up",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "parent_uri": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "type": "float",
                          "region": "Arms",
                          "group": "/Pose Controls/Arms",
                          "formula_count": 6
                        }
                      ],
                      "next": "2"
                    }
                  },
                  "next-page": {
                    "summary": "The page after the second modifier",
                    "value": {
                      "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                      "path": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                      "modifiers": [
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#pJCMForearmBend_L",
                          "id": "pJCMForearmBend_L",
                          "name": "pJCMForearmBend_L",
                          "label": "pJCMForearmBend_L",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "parent_uri": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "type": "float",
                          "region": "Arms",
                          "group": "/Joint Corrective",
                          "formula_count": 2
                        }
                      ],
                      "next": null
                    }
                  }
                }
              }
            }
          },
          "304": {
            "description": "the answer has the ETag given in If-None-Match; no body",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            }
          },
          "400": {
            "description": "A bad `limit`, `cursor` or path. Codes: `invalid-parameter`, `invalid-path`, `path-escape`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-parameter", "invalid-path", "path-escape", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "bad-limit": {
                    "summary": "A limit out of range",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "limit \"5000\" must be an integer from 1 to 1000",
                      "field": "limit",
                      "request_id": "e7a7856b667a8980029f8f366cbeb89c"
                    }
                  }
                }
              }
            }
          },
          "404": {
            "description": "No such file. Codes: `file-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "missing-file": {
                    "summary": "A file that is not in the cache",
                    "value": {
                      "type": "/problems/file-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "file-not-found",
                      "detail": "no file /data/dsond/Demo/Nothing Here.dsf/modifiers in the cache",
                      "request_id": "6e5e2861fcae68a64df60f7442b19756"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "414": {
            "description": "The content path is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsV1FilesPathModifiers",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "path",
            "in": "path",
            "required": true,
            "description": "as for the route's other methods",
            "schema": {
              "type": "string"
            },
            "x-dsond-spans-segments": true,
            "examples": {
              "foreign-origin": {
                "value": "data/dsond/Demo/DemoFigure.dsf"
              }
            }
          },
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/bundles": {
      "post": {
        "operationId": "postBundle",
        "summary": "Upload a content tree as one zip or tar (a DAZ package)",
        "description": "The body is a zip (PK), a tar, or a gzip-compressed tar, told apart by its bytes, not by Content-Type. Its index is read and checked whole first (the entry count against --max-bundle-entries, the declared sizes of its DSON files against --max-bundle-inflated-bytes): a bundle refused then changes nothing. Then every .dsf and .duf is extracted (stored or deflated, checked against its size and CRC-32) and ingested as an upload of it alone would be, each in its own transaction, with the writer held only while it is stored. An entry's content path is its name without a first folder named `Content` (DAZ packages: `Content/data/...`); names that are absolute, have a drive letter or a `..` segment, or are not UTF-8 fail, as do entries past --max-bundle-entry-bytes and files that are not good DSON, each alone, with its code. Other files (textures, Manifest.dsx) are skipped, as are links and second entries of one content path (the first wins). The answer lists every entry but folders, in archive order.",
        "tags": [
          "files"
        ],
        "parameters": [
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          },
          {
            "$ref": "#/components/parameters/Origin"
          }
        ],
        "requestBody": {
          "required": true,
          "description": "A zip, tar or .tar.gz; the bytes decide which.",
          "content": {
            "application/zip": {
              "schema": {
                "type": "string",
                "contentMediaType": "application/zip",
                "description": "the archive's bytes"
              },
              "examples": {
                "demo-package": {
                  "summary": "The demo files as a DAZ package (deploy/demo/DemoPackage.zip); the figure and its morphs are in the cache already",
                  "externalValue": "../deploy/demo/DemoPackage.zip"
                },
                "not-an-archive": {
                  "summary": "A body that is no archive",
                  "value": "not a zip"
                }
              }
            },
            "application/x-tar": {
              "schema": {
                "type": "string",
                "contentMediaType": "application/x-tar"
              }
            },
            "application/gzip": {
              "schema": {
                "type": "string",
                "contentMediaType": "application/gzip"
              }
            },
            "application/octet-stream": {
              "schema": {
                "type": "string",
                "contentMediaType": "application/octet-stream"
              }
            }
          }
        },
        "responses": {
          "200": {
            "description": "the archive was read; every file's result (some may have failed)",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/BundleResult"
                },
                "examples": {
                  "demo-package": {
                    "summary": "Two new files, two already there, the manifest skipped",
                    "value": {
                      "format": "zip",
                      "entries": 5,
                      "created": 2,
                      "replaced": 0,
                      "unchanged": 2,
                      "failed": 0,
                      "skipped": 1,
                      "files": [
                        {
                          "name": "Manifest.dsx",
                          "status": "skipped",
                          "code": "not-dson-extension",
                          "detail": "not a .dsf or .duf file: a bundle stores only DSON files"
                        },
                        {
                          "name": "Content/data/dsond/Demo/DemoFigure.dsf",
                          "status": "unchanged",
                          "path": "/data/dsond/Demo/DemoFigure.dsf",
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "bytes": 54519,
                          "nodes": 22,
                          "modifiers": 0,
                          "formulas": 0,
                          "unresolved": 0
                        },
                        {
                          "name": "Content/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "status": "unchanged",
                          "path": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "bytes": 8119,
                          "nodes": 0,
                          "modifiers": 3,
                          "formulas": 18,
                          "unresolved": 0
                        },
                        {
                          "name": "Content/Scenes/dsond/DemoScene.duf",
                          "status": "created",
                          "path": "/Scenes/dsond/DemoScene.duf",
                          "uri": "/Scenes/dsond/DemoScene.duf",
                          "sha256": "3250e6635ff53ef35899a5cf8f6b62a020ab793a240383109f97cc832b521264",
                          "bytes": 8228,
                          "nodes": 0,
                          "modifiers": 0,
                          "formulas": 0,
                          "unresolved": 0
                        },
                        {
                          "name": "Content/Presets/dsond/DemoWave.duf",
                          "status": "created",
                          "path": "/Presets/dsond/DemoWave.duf",
                          "uri": "/Presets/dsond/DemoWave.duf",
                          "sha256": "8ad5de37e2204d88097bdcbee011e31e82dc25007189976a2dc65d3eb700f636",
                          "bytes": 1125,
                          "nodes": 0,
                          "modifiers": 0,
                          "formulas": 0,
                          "unresolved": 0
                        }
                      ]
                    }
                  }
                }
              }
            }
          },
          "400": {
            "description": "Not an archive, a damaged one, or no body; nothing changed. Codes: `not-an-archive`, `corrupt-archive` (with `offset`), `empty-body`, `invalid-content-length`, `invalid-path`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": [
                            "not-an-archive",
                            "corrupt-archive",
                            "empty-body",
                            "invalid-content-length",
                            "invalid-path"
                          ]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "not-an-archive": {
                    "summary": "A body that is no archive",
                    "value": {
                      "type": "/problems/not-an-archive",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "not-an-archive",
                      "detail": "the body is neither a zip, a tar nor a gzip-compressed tar (recognised by their first bytes)",
                      "request_id": "676d87d9fe1ba2dc1e0ce68e935b2496"
                    }
                  }
                }
              }
            }
          },
          "401": {
            "description": "The server has a token (--token-file) and the request has no `Authorization: Bearer` header. Codes: `unauthorized`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "WWW-Authenticate": {
                "$ref": "#/components/headers/WWW-Authenticate"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 401
                        },
                        "code": {
                          "enum": [
                            "unauthorized"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "403": {
            "description": "The bearer token is not the server's. Codes: `forbidden`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 403
                        },
                        "code": {
                          "enum": [
                            "forbidden"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "405": {
            "description": "The server was started --read-only (or --follow): it never writes its cache; write to the writer. `Allow` lists the methods the path still takes (none for POST /v1/bundles, which then has no Allow header). Codes: `read-only`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Allow": {
                "description": "the methods the path takes that do not write",
                "schema": {
                  "type": "string"
                }
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 405
                        },
                        "code": {
                          "enum": [
                            "read-only"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "411": {
            "description": "Neither Content-Length nor chunked. Codes: `length-required`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 411
                        },
                        "code": {
                          "enum": [
                            "length-required"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "413": {
            "description": "Past a bound, before anything is stored: the body (--max-body-bytes), the entries (--max-bundle-entries, `limit_entries`), the DSON files' declared bytes together (--max-bundle-inflated-bytes, `limit_bytes`), a .tar.gz's inflated tar (--max-inflated-bytes). Codes: `body-too-large`, `too-many-entries`, `bundle-too-large`, `inflated-too-large`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 413
                        },
                        "code": {
                          "enum": [
                            "body-too-large",
                            "too-many-entries",
                            "bundle-too-large",
                            "inflated-too-large"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "500": {
            "description": "The server failed. Codes: `cache-error`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": [
                            "cache-error",
                            "out-of-memory",
                            "internal"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy. Codes: `cache-busy`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": [
                            "cache-busy"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "415": {
            "$ref": "#/components/responses/UnsupportedMediaType"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "507": {
            "description": "The disk under the cache is full: nothing of the write was stored. Delete files (DELETE works on a full disk) or free space on the disk, then retry; GET /readyz answers 503 `insufficient-storage` until space is back. Codes: `insufficient-storage`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 507
                        },
                        "code": {
                          "enum": [
                            "insufficient-storage"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        },
        "security": [
          {
            "bearerToken": []
          }
        ]
      },
      "options": {
        "operationId": "optionsV1Bundles",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": [
          "browsers"
        ],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/nodes": {
      "get": {
        "operationId": "getNode",
        "summary": "One node in full, or a search of the whole cache",
        "description": "With `uri`: one node. A definition (`kind` `definition`) answers every field read from the file, the effective inherits_scale, channels with values and limits, parent, children and derived nodes as URIs. A URI that names a scene instance (`SCENE.duf#instance_id`; looked up before the scene's own definitions, as transform queries do) answers the instance (`kind` `instance`): its definition and whether that is in the cache (`stand_in`), its parent and children (instances of the scene), parent_in_place, conform_target, its overrides and preview.\n\nWithout `uri`: a search of every file's definitions and then every scene's instances, matching all of `name`, `label`, `type` and `file` that are given (at least one). Each is exact, or a prefix when it ends in `*` (`name=lShldr*`; the `*` is the only special character, and only at the end). Names and types match exactly, labels ASCII case-insensitively, files as content paths do. The search walks one index (an exact name, else an exact label, an exact file, a name prefix, a label prefix, a file prefix, else the type) in its order and checks the other filters on the rows it meets; pages are `limit` long and `next` continues them (a cursor belongs to the search that made it).",
        "tags": ["nodes"],
        "parameters": [
          {
            "name": "uri",
            "in": "query",
            "required": false,
            "description": "the node's URI, `FILE#ID` (percent-encode `#` as `%23` in the query); a scene instance's is `SCENE#instance_id`. Without it, the other parameters search.",
            "schema": {
              "type": "string"
            },
            "examples": {
              "forearm": {
                "summary": "The demo figure's left forearm",
                "value": "/data/dsond/Demo/DemoFigure.dsf#l_forearm"
              },
              "file-uri": {
                "summary": "A file's URI, not a node's",
                "value": "/data/dsond/Demo/DemoFigure.dsf"
              },
              "missing-node": {
                "summary": "A node the file does not have",
                "value": "/data/dsond/Demo/DemoFigure.dsf#tail"
              },
              "instance": {
                "summary": "The demo scene's instance of the left forearm",
                "value": "/Scenes/dsond/DemoScene.duf#l_forearm-1"
              },
              "uri-and-search": {
                "summary": "uri and a search parameter together",
                "value": "/data/dsond/Demo/DemoFigure.dsf#l_forearm"
              }
            }
          },
          {
            "name": "name",
            "in": "query",
            "required": false,
            "description": "search: the name, exactly, or a prefix ending in `*`; case-sensitive (a node's name falls back to its id)",
            "schema": {
              "type": "string"
            },
            "examples": {
              "search-name-prefix": {
                "summary": "Nodes whose name starts with l_, two a page",
                "value": "l_*"
              },
              "uri-and-search": {
                "summary": "uri and a search parameter together",
                "value": "l_forearm"
              },
              "empty-prefix": {
                "summary": "A prefix with nothing before the *",
                "value": "*"
              }
            }
          },
          {
            "name": "label",
            "in": "query",
            "required": false,
            "description": "search: the label, exactly or as a prefix ending in `*`, ASCII case-insensitively",
            "schema": {
              "type": "string"
            },
            "examples": {
              "search-label": {
                "summary": "Definitions and instances labelled \"Left Fore...\", in any case",
                "value": "left fore*"
              }
            }
          },
          {
            "name": "type",
            "in": "query",
            "required": false,
            "description": "search: the type (`figure`, `bone`, `node`, `prop`, `camera`, `light`...; an instance's is its preview's), exactly or as a prefix ending in `*`",
            "schema": {
              "type": "string"
            },
            "examples": {
              "search-figures": {
                "summary": "Every figure, definitions and scene instances",
                "value": "figure"
              }
            }
          },
          {
            "name": "file",
            "in": "query",
            "required": false,
            "description": "search: the content path of a file, written as in URIs (`/data/Daz%203D/Genesis%209/Base/Genesis9.dsf`), or a prefix of one ending in `*` (a folder: `/data/Daz%203D/*`); case-insensitive",
            "schema": {
              "type": "string"
            },
            "examples": {
              "search-file": {
                "summary": "The instances of the scenes under /Scenes/dsond/ (the answer shortened)",
                "value": "/Scenes/dsond/*"
              }
            }
          },
          {
            "name": "kind",
            "in": "query",
            "required": false,
            "description": "search: only definitions (`node_library` entries) or only scene instances",
            "schema": {
              "type": "string",
              "enum": ["definition", "instance"]
            },
            "examples": {
              "search-file": {
                "summary": "The instances of the scenes under /Scenes/dsond/ (the answer shortened)",
                "value": "instance"
              }
            }
          },
          {
            "name": "limit",
            "in": "query",
            "required": false,
            "description": "search: page size, in decimal digits (no sign, no space)",
            "schema": {
              "type": "integer",
              "minimum": 1,
              "maximum": 1000,
              "default": 100
            },
            "examples": {
              "search-name-prefix": {
                "summary": "Nodes whose name starts with l_, two a page",
                "value": 2
              }
            }
          },
          {
            "$ref": "#/components/parameters/Cursor"
          },
          {
            "$ref": "#/components/parameters/IfNoneMatch"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "the node",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "oneOf": [
                    {
                      "$ref": "#/components/schemas/Node"
                    },
                    {
                      "$ref": "#/components/schemas/NodeInstance"
                    },
                    {
                      "$ref": "#/components/schemas/NodeSearchResult"
                    }
                  ]
                },
                "examples": {
                  "instance": {
                    "summary": "The demo scene's instance of the left forearm",
                    "value": {
                      "uri": "/Scenes/dsond/DemoScene.duf#l_forearm-1",
                      "kind": "instance",
                      "file": "/Scenes/dsond/DemoScene.duf",
                      "id": "l_forearm-1",
                      "name": "l_forearm",
                      "label": "Left Forearm",
                      "type": "bone",
                      "definition": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                      "definition_as_written": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                      "stand_in": false,
                      "parent": "/Scenes/dsond/DemoScene.duf#l_upperarm-1",
                      "parent_as_written": "#l_upperarm-1",
                      "parent_in_place": false,
                      "conform_target": null,
                      "rotation_order": null,
                      "inherits_scale": null,
                      "preview": {
                        "type": "bone",
                        "center_point": [43, 141, -4],
                        "end_point": [68, 140, -3],
                        "rotation_order": "XYZ"
                      },
                      "overrides": {
                        "rotation": {
                          "y": {
                            "current_value": -45
                          }
                        }
                      },
                      "children": ["/Scenes/dsond/DemoScene.duf#l_hand-1"]
                    }
                  },
                  "search-name-prefix": {
                    "summary": "Nodes whose name starts with l_, two a page",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_foot",
                          "kind": "definition",
                          "id": "l_foot",
                          "name": "l_foot",
                          "label": "Left Foot",
                          "type": "bone",
                          "parent": "#l_shin",
                          "file": "/data/dsond/Demo/DemoFigure.dsf"
                        },
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "kind": "definition",
                          "id": "l_forearm",
                          "name": "l_forearm",
                          "label": "Left Forearm",
                          "type": "bone",
                          "parent": "#l_upperarm",
                          "file": "/data/dsond/Demo/DemoFigure.dsf"
                        }
                      ],
                      "next": "dn.6c5f666f726561726d.1.10"
                    }
                  },
                  "search-label": {
                    "summary": "Definitions and instances labelled \"Left Fore...\", in any case",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "kind": "definition",
                          "id": "l_forearm",
                          "name": "l_forearm",
                          "label": "Left Forearm",
                          "type": "bone",
                          "parent": "#l_upperarm",
                          "file": "/data/dsond/Demo/DemoFigure.dsf"
                        },
                        {
                          "uri": "/Scenes/dsond/DemoScene.duf#l_forearm-1",
                          "kind": "instance",
                          "id": "l_forearm-1",
                          "name": "l_forearm",
                          "label": "Left Forearm",
                          "type": "bone",
                          "parent": "#l_upperarm-1",
                          "file": "/Scenes/dsond/DemoScene.duf",
                          "definition": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "stand_in": false
                        }
                      ],
                      "next": null
                    }
                  },
                  "search-figures": {
                    "summary": "Every figure, definitions and scene instances",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "kind": "definition",
                          "id": "DemoFigure",
                          "name": "DemoFigure",
                          "label": "dsond Demo Figure",
                          "type": "figure",
                          "parent": null,
                          "file": "/data/dsond/Demo/DemoFigure.dsf"
                        },
                        {
                          "uri": "/Scenes/dsond/DemoScene.duf#DemoFigure-1",
                          "kind": "instance",
                          "id": "DemoFigure-1",
                          "name": "DemoFigure",
                          "label": "dsond Demo Figure",
                          "type": "figure",
                          "parent": null,
                          "file": "/Scenes/dsond/DemoScene.duf",
                          "definition": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "stand_in": false
                        }
                      ],
                      "next": null
                    }
                  },
                  "search-file": {
                    "summary": "The instances of the scenes under /Scenes/dsond/ (the answer shortened)",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/Scenes/dsond/DemoScene.duf#DemoFigure-1",
                          "kind": "instance",
                          "id": "DemoFigure-1",
                          "name": "DemoFigure",
                          "label": "dsond Demo Figure",
                          "type": "figure",
                          "parent": null,
                          "file": "/Scenes/dsond/DemoScene.duf",
                          "definition": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "stand_in": false
                        }
                      ],
                      "next": null
                    }
                  },
                  "forearm": {
                    "summary": "The demo figure's left forearm",
                    "value": {
                      "uri": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                      "file": "/data/dsond/Demo/DemoFigure.dsf",
                      "id": "l_forearm",
                      "name": "l_forearm",
                      "type": "bone",
                      "label": "Left Forearm",
                      "source": null,
                      "parent": "/data/dsond/Demo/DemoFigure.dsf#l_upperarm",
                      "parent_as_written": "#l_upperarm",
                      "parent_resolved": true,
                      "rotation_order": "XYZ",
                      "inherits_scale": null,
                      "effective_inherits_scale": false,
                      "children": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"],
                      "derived": [],
                      "channels": {
                        "center_point": {
                          "x": {
                            "id": "x",
                            "label": "Origin X",
                            "visible": false,
                            "value": 43,
                            "base": 43.0,
                            "present": true
                          },
                          "y": {
                            "id": "y",
                            "label": "Origin Y",
                            "visible": false,
                            "value": 141,
                            "base": 141.0,
                            "present": true
                          },
                          "z": {
                            "id": "z",
                            "label": "Origin Z",
                            "visible": false,
                            "value": -4,
                            "base": -4.0,
                            "present": true
                          }
                        },
                        "end_point": {
                          "x": {
                            "id": "x",
                            "label": "End X",
                            "visible": false,
                            "value": 68,
                            "base": 68.0,
                            "present": true
                          },
                          "y": {
                            "id": "y",
                            "label": "End Y",
                            "visible": false,
                            "value": 140,
                            "base": 140.0,
                            "present": true
                          },
                          "z": {
                            "id": "z",
                            "label": "End Z",
                            "visible": false,
                            "value": -3,
                            "base": -3.0,
                            "present": true
                          }
                        },
                        "orientation": {
                          "x": {
                            "id": "x",
                            "label": "Orientation X",
                            "visible": false,
                            "value": 0,
                            "base": 0.0,
                            "present": true
                          },
                          "y": {
                            "id": "y",
                            "label": "Orientation Y",
                            "visible": false,
                            "value": 0,
                            "base": 0.0,
                            "present": true
                          },
                          "z": {
                            "id": "z",
                            "label": "Orientation Z",
                            "visible": false,
                            "value": -3,
                            "base": -3.0,
                            "present": true
                          }
                        },
                        "rotation": {
                          "x": {
                            "id": "x",
                            "label": "X Rotate",
                            "min": -80,
                            "max": 80,
                            "clamped": true,
                            "value": 0,
                            "base": 0.0,
                            "present": true
                          },
                          "y": {
                            "id": "y",
                            "label": "Y Rotate",
                            "min": -140,
                            "max": 10,
                            "clamped": true,
                            "value": 0,
                            "base": 0.0,
                            "present": true
                          },
                          "z": {
                            "id": "z",
                            "label": "Z Rotate",
                            "min": -10,
                            "max": 10,
                            "clamped": true,
                            "value": 0,
                            "base": 0.0,
                            "present": true
                          }
                        },
                        "translation": {
                          "x": {
                            "id": "x",
                            "label": "X Translate",
                            "min": -10000,
                            "max": 10000,
                            "clamped": false,
                            "value": 0,
                            "base": 0.0,
                            "present": true
                          },
                          "y": {
                            "id": "y",
                            "label": "Y Translate",
                            "min": -10000,
                            "max": 10000,
                            "clamped": false,
                            "value": 0,
                            "base": 0.0,
                            "present": true
                          },
                          "z": {
                            "id": "z",
                            "label": "Z Translate",
                            "min": -10000,
                            "max": 10000,
                            "clamped": false,
                            "value": 0,
                            "base": 0.0,
                            "present": true
                          }
                        },
                        "scale": {
                          "x": {
                            "id": "x",
                            "label": "X Scale",
                            "min": -10000,
                            "max": 10000,
                            "clamped": false,
                            "value": 1,
                            "base": 1.0,
                            "present": true
                          },
                          "y": {
                            "id": "y",
                            "label": "Y Scale",
                            "min": -10000,
                            "max": 10000,
                            "clamped": false,
                            "value": 1,
                            "base": 1.0,
                            "present": true
                          },
                          "z": {
                            "id": "z",
                            "label": "Z Scale",
                            "min": -10000,
                            "max": 10000,
                            "clamped": false,
                            "value": 1,
                            "base": 1.0,
                            "present": true
                          }
                        },
                        "general_scale": {
                          "id": "general_scale",
                          "label": "Scale",
                          "min": -10000,
                          "max": 10000,
                          "clamped": false,
                          "value": 1,
                          "base": 1.0,
                          "present": true
                        }
                      }
                    }
                  }
                }
              }
            }
          },
          "304": {
            "description": "the answer has the ETag given in If-None-Match; no body",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            }
          },
          "400": {
            "description": "No `uri` and no search, `uri` and a search together, a `uri` that does not parse, a search term that is empty or not UTF-8, a `file` that is not a content path, a bad `limit` or `cursor`. Codes: `invalid-parameter`, `invalid-uri`, `invalid-path`, `path-escape`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-parameter", "invalid-uri", "invalid-path", "path-escape", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "no-uri": {
                    "summary": "Without uri",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "give ?uri=FILE%23ID for one node, or search with name, label, type or file",
                      "field": "uri",
                      "request_id": "34f009e04921c0921c7637eae5b73d57"
                    }
                  },
                  "uri-and-search": {
                    "summary": "uri and a search parameter together",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "uri names one node; name, label, type, file and kind search for many: give one or the other",
                      "field": "uri",
                      "request_id": "8d2c4a1f6e3b4d5a9c7e0f1a2b3c4d5e"
                    }
                  },
                  "empty-prefix": {
                    "summary": "A prefix with nothing before the *",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "name is empty: give a text, or a prefix followed by '*' (\"lShldr*\")",
                      "field": "name",
                      "request_id": "1f2e3d4c5b6a49788796a5b4c3d2e1f0"
                    }
                  },
                  "file-uri": {
                    "summary": "A file's URI, not a node's",
                    "value": {
                      "type": "/problems/invalid-uri",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-uri",
                      "detail": "uri \"/data/dsond/Demo/DemoFigure.dsf\" is not a node URI (expected /path/file.dsf#node_id)",
                      "field": "uri",
                      "request_id": "70d781497b90c965f6f7635de9bac6dd"
                    }
                  }
                }
              }
            }
          },
          "404": {
            "description": "No such file or node. Codes: `file-not-found`, `node-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found", "node-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "missing-node": {
                    "summary": "A node the file does not have",
                    "value": {
                      "type": "/problems/node-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "node-not-found",
                      "detail": "uri: file /data/dsond/Demo/DemoFigure.dsf has no node \"tail\"",
                      "field": "uri",
                      "request_id": "42a47770bbd00a20bc2ac9c0761c4c4b"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "414": {
            "description": "The file path of `uri` is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsV1Nodes",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/modifiers": {
      "get": {
        "operationId": "getModifier",
        "summary": "One modifier with its formulas",
        "description": "A modifier_library entry: its parent as written and resolved, its channel (an alias's target too), region and group, how many morph deltas and skin joints it has (they are not kept), its formulas as written and resolved, and the outputs they drive.",
        "tags": ["modifiers"],
        "parameters": [
          {
            "name": "uri",
            "in": "query",
            "required": true,
            "description": "the modifier's URI, `FILE#ID` (percent-encode `#` as `%23` in the query)",
            "schema": {
              "type": "string"
            },
            "examples": {
              "corrective": {
                "summary": "The demo morphs' forearm corrective",
                "value": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#pJCMForearmBend_L"
              },
              "file-uri": {
                "summary": "A file's URI, not a modifier's",
                "value": "/data/dsond/Demo/Morphs/DemoMorphs.dsf"
              },
              "missing-modifier": {
                "summary": "A modifier the file does not have",
                "value": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#NoSuchDial"
              },
              "missing-file": {
                "summary": "A file that is not in the cache",
                "value": "/data/dsond/Demo/Nothing Here.dsf#LongArms"
              }
            }
          },
          {
            "$ref": "#/components/parameters/IfNoneMatch"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "the modifier",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/Modifier"
                },
                "examples": {
                  "corrective": {
                    "summary": "The demo morphs' forearm corrective",
                    "value": {
                      "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#pJCMForearmBend_L",
                      "file": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                      "id": "pJCMForearmBend_L",
                      "name": "pJCMForearmBend_L",
                      "label": "pJCMForearmBend_L",
                      "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                      "parent_uri": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                      "channel": {
                        "id": "value",
                        "type": "float",
                        "value": 0.0,
                        "current_value": null,
                        "min": 0.0,
                        "max": 1.0,
                        "clamped": true,
                        "locked": false,
                        "target_channel": null,
                        "target_uri": null
                      },
                      "region": "Arms",
                      "group": "/Joint Corrective",
                      "delta_count": 0,
                      "skin_count": 0,
                      "formulas": [
                        {
                          "output": "DemoFigure:#pJCMForearmBend_L?value",
                          "stage": "sum",
                          "operations": [
                            {
                              "op": "push",
                              "url": "l_forearm:/data/dsond/Demo/DemoFigure.dsf#l_forearm?rotation/y"
                            },
                            {
                              "op": "push",
                              "val": [-90, 1, 0, 0, 0]
                            },
                            {
                              "op": "push",
                              "val": [0, 0, 0, 0, 0]
                            },
                            {
                              "op": "push",
                              "val": 2
                            },
                            {
                              "op": "spline_tcb"
                            }
                          ],
                          "output_uri": "DemoFigure:/data/dsond/Demo/Morphs/DemoMorphs.dsf#pJCMForearmBend_L?value",
                          "inputs": ["l_forearm:/data/dsond/Demo/DemoFigure.dsf#l_forearm?rotation/y"]
                        },
                        {
                          "output": "l_hand:/data/dsond/Demo/DemoFigure.dsf#l_hand?rotation/x",
                          "stage": "sum",
                          "operations": [
                            {
                              "op": "push",
                              "url": "DemoFigure:#pJCMForearmBend_L?value"
                            },
                            {
                              "op": "push",
                              "val": 20
                            },
                            {
                              "op": "mult"
                            }
                          ],
                          "output_uri": "l_hand:/data/dsond/Demo/DemoFigure.dsf#l_hand?rotation/x",
                          "inputs": ["DemoFigure:/data/dsond/Demo/Morphs/DemoMorphs.dsf#pJCMForearmBend_L?value"]
                        }
                      ],
                      "drives": ["DemoFigure:/data/dsond/Demo/Morphs/DemoMorphs.dsf#pJCMForearmBend_L?value", "l_hand:/data/dsond/Demo/DemoFigure.dsf#l_hand?rotation/x"]
                    }
                  }
                }
              }
            }
          },
          "304": {
            "description": "the answer has the ETag given in If-None-Match; no body",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            }
          },
          "400": {
            "description": "No `uri`, or one that does not parse. Codes: `invalid-parameter`, `invalid-uri`, `invalid-path`, `path-escape`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-parameter", "invalid-uri", "invalid-path", "path-escape", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "no-uri": {
                    "summary": "Without uri",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "give the modifier as ?uri=FILE%23ID",
                      "field": "uri",
                      "request_id": "34f009e04921c0921c7637eae5b73d57"
                    }
                  },
                  "file-uri": {
                    "summary": "A file's URI, not a modifier's",
                    "value": {
                      "type": "/problems/invalid-uri",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-uri",
                      "detail": "uri \"/data/dsond/Demo/Morphs/DemoMorphs.dsf\" is not a modifier URI (expected /path/file.dsf#modifier_id)",
                      "field": "uri",
                      "request_id": "8b4d6a42d114fd515f47b5e97f122b10"
                    }
                  }
                }
              }
            }
          },
          "404": {
            "description": "No such file or modifier. Codes: `file-not-found`, `modifier-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found", "modifier-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "missing-modifier": {
                    "summary": "A modifier the file does not have",
                    "value": {
                      "type": "/problems/modifier-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "modifier-not-found",
                      "detail": "uri: file /data/dsond/Demo/Morphs/DemoMorphs.dsf has no modifier \"NoSuchDial\"",
                      "field": "uri",
                      "request_id": "aa757246d3ec0fc997922b664e606182"
                    }
                  },
                  "missing-file": {
                    "summary": "A file that is not in the cache",
                    "value": {
                      "type": "/problems/file-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "file-not-found",
                      "detail": "uri: no file /data/dsond/Demo/Nothing Here.dsf in the cache",
                      "field": "uri",
                      "request_id": "26ca3e56e93e4be796cc6702eb8b4073"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "414": {
            "description": "The file path of `uri` is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsV1Modifiers",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/unresolved": {
      "get": {
        "operationId": "listUnresolved",
        "summary": "Every reference whose target is not (yet) in the cache",
        "description": "",
        "tags": ["nodes"],
        "parameters": [
          {
            "name": "limit",
            "in": "query",
            "required": false,
            "description": "page size, in decimal digits (no sign, no space)",
            "schema": {
              "type": "integer",
              "minimum": 1,
              "maximum": 1000,
              "default": 100
            },
            "examples": {
              "all": {
                "summary": "The first page",
                "value": 10
              },
              "bad-limit": {
                "summary": "A limit that is not a number",
                "value": "ten"
              }
            }
          },
          {
            "$ref": "#/components/parameters/Cursor"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "a page of references",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/UnresolvedList"
                },
                "examples": {
                  "all": {
                    "summary": "The first page",
                    "value": {
                      "unresolved": [],
                      "next": null
                    }
                  }
                }
              }
            }
          },
          "400": {
            "description": "A bad `limit` or `cursor`, or a URL with a NUL byte. Codes: `invalid-parameter`, `invalid-path`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-parameter", "invalid-path"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "bad-limit": {
                    "summary": "A limit that is not a number",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "limit \"ten\" must be an integer from 1 to 1000",
                      "field": "limit",
                      "request_id": "f7bd1df6a5435979776b16cc90027f0a"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy; retry. Or dsond is stopping and gave up on the request (nothing of it was stored); retry against another instance. Codes: `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsV1Unresolved",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/changes": {
      "get": {
        "operationId": "getChanges",
        "summary": "The change feed: files ingested, replaced and deleted, by sequence number",
        "description": "Every committed change of a file (an upload, a bundle's file, a scan's ingest or drop, a delete) is one change, recorded in the same transaction as the change itself, with a sequence number that only grows and is never reused. Page with `since` (the previous answer's `next`) and `limit`. With `wait`, a request that finds nothing newer than `since` while `since` is the latest waits (its connection parked: no worker thread is held) until a change commits, or `wait` seconds (at most --max-changes-wait; a longer wait is cut to it), then answers what there is. A `since` past `latest` (a cache that was rebuilt: compare `cache_id`) is answered at once. The feed keeps the last --max-change-log changes; an older `since` is 410 `changes-pruned`. Not a write: no token is needed, and a read-only server answers it from its own copy.",
        "tags": [
          "replicas"
        ],
        "parameters": [
          {
            "$ref": "#/components/parameters/Since"
          },
          {
            "$ref": "#/components/parameters/Limit"
          },
          {
            "$ref": "#/components/parameters/Wait"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "the changes after `since`, oldest first",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/ChangeFeed"
                },
                "examples": {
                  "from-the-start": {
                    "summary": "Every change, from the beginning",
                    "value": {
                      "cache_id": "99c27bd3df4ea01bfde260ef165b2c17",
                      "changes": [
                        {
                          "seq": 1,
                          "kind": "ingest",
                          "path": "/data/dsond/Demo/DemoFigure.dsf",
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1,
                          "at": "2026-12-15T03:56:57.177Z"
                        },
                        {
                          "seq": 2,
                          "kind": "ingest",
                          "path": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1,
                          "at": "2026-12-15T03:56:57.372Z"
                        }
                      ],
                      "next": 2,
                      "latest": 2,
                      "oldest": 1
                    }
                  },
                  "long-poll": {
                    "summary": "Wait a second for a change after the latest; none comes",
                    "value": {
                      "cache_id": "99c27bd3df4ea01bfde260ef165b2c17",
                      "changes": [],
                      "next": 2,
                      "latest": 2,
                      "oldest": 1
                    }
                  }
                }
              }
            }
          },
          "400": {
            "description": "A `since`, `limit` or `wait` that is not decimal digits, or out of range. Codes: `invalid-parameter`, `invalid-path`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": [
                            "invalid-parameter",
                            "invalid-path"
                          ]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "bad-since": {
                    "summary": "A negative since",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "since \"-1\" must be a sequence number (decimal digits) of the change feed",
                      "field": "since",
                      "request_id": "5625cd49e7c9cf892caffc4d0601a456"
                    }
                  }
                }
              }
            }
          },
          "410": {
            "description": "The changes after `since` were pruned (the feed keeps --max-change-log): the problem's `oldest`, `latest` and `cache_id` say what is kept; start again from GET /v1/snapshot or the file list. Codes: `changes-pruned`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 410
                        },
                        "code": {
                          "enum": [
                            "changes-pruned"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "500": {
            "description": "The server failed. Codes: `cache-error`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": [
                            "cache-error",
                            "out-of-memory",
                            "internal"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "More long polls wait than --max-change-waiters (retry, or ask without `wait`), the cache is busy, or the server stops. Codes: `too-many-waiters`, `cache-busy`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Retry-After": {
                "description": "seconds to wait before retrying: 1",
                "required": true,
                "schema": {
                  "type": "string"
                }
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": [
                            "too-many-waiters",
                            "cache-busy",
                            "draining"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      },
      "options": {
        "operationId": "optionsV1Changes",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": [
          "browsers"
        ],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/snapshot": {
      "get": {
        "operationId": "getSnapshot",
        "summary": "A consistent copy of the whole cache, as an SQLite file",
        "description": "For read replicas to start from (`dsond snapshot --from URL` fetches it into a cache file; `dsond serve --follow URL` fetches a new one when the change feed moves). The copy is made by SQLite's backup API inside one read transaction, so it is the cache at one moment (the change `X-Change-Seq` and everything before it, nothing after), and writers are not held up meanwhile; it is written to a temporary file beside the cache (in rollback-journal mode, so that it opens read-only as one file), which is unlinked before it is streamed: nothing is left behind. While the copy is made the request is parked and holds no worker thread. At most --max-snapshots are made at once. HEAD makes the copy too, and answers its size.",
        "tags": [
          "replicas"
        ],
        "parameters": [
          {
            "$ref": "#/components/parameters/RequestId"
          }
        ],
        "responses": {
          "200": {
            "description": "the cache file",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "X-Change-Seq": {
                "description": "the newest change in the copy: follow the feed from it",
                "required": true,
                "schema": {
                  "type": "string"
                }
              },
              "X-Cache-Id": {
                "description": "the cache's identity (the change feed's cache_id)",
                "required": true,
                "schema": {
                  "type": "string"
                }
              }
            },
            "content": {
              "application/vnd.sqlite3": {
                "schema": {
                  "type": "string",
                  "contentMediaType": "application/vnd.sqlite3",
                  "description": "an SQLite 3 database file (its first 16 bytes are `SQLite format 3` and a NUL)"
                },
                "examples": {
                  "snapshot": {
                    "summary": "The demo cache",
                    "value": "SQLite format 3"
                  }
                }
              }
            }
          },
          "500": {
            "description": "The copy failed (the cache's folder is not writable, the disk is full). Codes: `snapshot-failed`, `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": [
                            "snapshot-failed",
                            "cache-error",
                            "cache-open",
                            "out-of-memory",
                            "internal"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "--max-snapshots copies are being made (retry after `Retry-After`), or the server stops. Codes: `snapshot-busy`, `draining`, `cache-busy`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Retry-After": {
                "description": "seconds to wait before retrying: 1",
                "required": true,
                "schema": {
                  "type": "string"
                }
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": [
                            "snapshot-busy",
                            "draining",
                            "cache-busy"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      },
      "options": {
        "operationId": "optionsV1Snapshot",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": [
          "browsers"
        ],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/scan": {
      "get": {
        "operationId": "getScan",
        "summary": "The scan's state, counts, rate and failures",
        "description": "`idle` before the first scan; the last scan's report after it.",
        "tags": ["scan"],
        "parameters": [
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "the scan",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/ScanStatus"
                },
                "examples": {
                  "status": {
                    "summary": "The scan's state",
                    "value": {
                      "state": "idle",
                      "running": false
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      },
      "post": {
        "operationId": "startScan",
        "summary": "Scan the content roots in the background",
        "description": "Walks the roots and ingests every .dsf and .duf, each file in its own transaction; rescans read only changed files and drop files gone from disk. Follow it with GET /v1/scan.",
        "tags": ["scan"],
        "parameters": [
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          },
          {
            "$ref": "#/components/parameters/Origin"
          },
          {
            "$ref": "#/components/parameters/ContentEncoding"
          }
        ],
        "responses": {
          "202": {
            "description": "started; the first report",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Location": {
                "$ref": "#/components/headers/ScanLocation"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/ScanStatus"
                },
                "examples": {
                  "start": {
                    "summary": "Start a scan",
                    "value": {
                      "state": "walking"
                    }
                  }
                }
              }
            }
          },
          "401": {
            "description": "The server has a token (--token-file) and the request has no `Authorization: Bearer` header. Codes: `unauthorized`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "WWW-Authenticate": {
                "$ref": "#/components/headers/WWW-Authenticate"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 401
                        },
                        "code": {
                          "enum": ["unauthorized"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "403": {
            "description": "The bearer token is not the server's, or the request carries an Origin that is neither a --cors-origin nor dsond's own. Codes: `forbidden`, `origin-not-allowed`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 403
                        },
                        "code": {
                          "enum": ["forbidden", "origin-not-allowed"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "405": {
            "description": "The server was started --read-only (or --follow): it never writes its cache; write to the writer. `Allow` lists the methods the path still takes (none for POST /v1/bundles, which then has no Allow header). Codes: `read-only`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "Allow": {
                "description": "the methods the path takes that do not write",
                "schema": {
                  "type": "string"
                }
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 405
                        },
                        "code": {
                          "enum": [
                            "read-only"
                          ]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "409": {
            "description": "A scan runs already, or there is no content root. Codes: `scan-running`, `no-content-roots`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 409
                        },
                        "code": {
                          "enum": ["scan-running", "no-content-roots"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "415": {
            "$ref": "#/components/responses/UnsupportedMediaType"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        },
        "security": [
          {
            "bearerToken": []
          }
        ]
      },
      "options": {
        "operationId": "optionsV1Scan",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/transforms": {
      "get": {
        "operationId": "getTransforms",
        "summary": "World transforms, with the request in the query",
        "description": "The POST request as query parameters, for curl: `figure`, `node` (repeatable), `clamp`, `strict`, `pose`, `time`, `include` (`include=values`, `include=local`, repeatable); every other parameter is a channel key with its value, a dial's too (`LongArms?value=1`). The key is parsed after HTTP decodes the parameter once, so it is written exactly as in JSON, with `%23` for a `#` inside it (`/data/dsond/Demo/Morphs/DemoMorphs.dsf%23LongArms?value=0.5`).",
        "tags": ["transforms"],
        "parameters": [
          {
            "name": "figure",
            "in": "query",
            "schema": {
              "type": "string"
            },
            "description": "see TransformRequest.figure",
            "examples": {
              "posed-figure": {
                "summary": "The whole demo figure with the left upper arm raised",
                "value": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure"
              },
              "missing-pose": {
                "summary": "A pose preset that is not in the cache",
                "value": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure"
              }
            }
          },
          {
            "name": "node",
            "in": "query",
            "schema": {
              "type": "array",
              "items": {
                "type": "string"
              }
            },
            "style": "form",
            "explode": true,
            "description": "see TransformRequest.nodes (repeat the parameter)",
            "examples": {
              "hand": {
                "summary": "The left hand under two channels",
                "value": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"]
              },
              "two-nodes": {
                "summary": "Two nodes at rest",
                "value": ["/data/dsond/Demo/DemoFigure.dsf#l_hand", "/data/dsond/Demo/DemoFigure.dsf#r_hand"]
              },
              "strict": {
                "summary": "A key that addresses no node, with strict",
                "value": ["/data/dsond/Demo/DemoFigure.dsf#head"]
              },
              "unknown-property": {
                "summary": "A property that is not a channel",
                "value": ["/data/dsond/Demo/DemoFigure.dsf#head"]
              },
              "dial-values": {
                "summary": "The left hand with the LongArms dial at 1 and the forearm bent -45 degrees, with include=values: the corrective follows the bend and turns the hand",
                "value": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"]
              },
              "dial-by-uri": {
                "summary": "A dial by its URI (in the URL the key's # is %23)",
                "value": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"]
              },
              "local": {
                "summary": "The left hand's world and local matrices, the forearm bent -90 degrees (the corrective turns the hand 20 degrees about x)",
                "value": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"]
              }
            }
          },
          {
            "name": "clamp",
            "in": "query",
            "schema": {
              "type": "boolean",
              "default": true
            }
          },
          {
            "name": "strict",
            "in": "query",
            "schema": {
              "type": "boolean",
              "default": false
            },
            "examples": {
              "strict": {
                "summary": "A key that addresses no node, with strict",
                "value": true
              }
            }
          },
          {
            "name": "pose",
            "in": "query",
            "schema": {
              "type": "string"
            },
            "examples": {
              "missing-pose": {
                "summary": "A pose preset that is not in the cache",
                "value": "/Presets/dsond/Nothing Here.duf"
              }
            }
          },
          {
            "name": "time",
            "in": "query",
            "schema": {
              "type": "number",
              "default": 0
            },
            "description": "see TransformRequest.time; written as JSON writes numbers (`0x10`, `inf`, `+1` are 400 invalid-parameter)",
            "examples": {
              "hex-time": {
                "summary": "A time that strtod reads and JSON does not write",
                "value": "0x10"
              }
            }
          },
          {
            "name": "include",
            "in": "query",
            "schema": {
              "type": "array",
              "items": {
                "type": "string",
                "enum": ["values", "local"]
              }
            },
            "style": "form",
            "explode": true,
            "description": "`include=values`, `include=local` (both: repeat it): see TransformRequest.include",
            "examples": {
              "dial-values": {
                "summary": "The left hand with the LongArms dial at 1 and the forearm bent -45 degrees, with include=values: the corrective follows the bend and turns the hand",
                "value": ["values"]
              },
              "local": {
                "summary": "The left hand's world and local matrices, the forearm bent -90 degrees (the corrective turns the hand 20 degrees about x)",
                "value": ["local"]
              }
            }
          },
          {
            "name": "channels",
            "in": "query",
            "schema": {
              "type": "object",
              "additionalProperties": {
                "type": "number"
              }
            },
            "style": "form",
            "explode": true,
            "description": "channel keys and values, each its own parameter (`l_upperarm?rotation/z=45`); values are written as JSON writes numbers (`0x10`, `inf`, `+1` are 400 invalid-channel-value)",
            "examples": {
              "posed-figure": {
                "summary": "The whole demo figure with the left upper arm raised",
                "value": {
                  "l_upperarm?rotation/z": 45
                }
              },
              "hand": {
                "summary": "The left hand under two channels",
                "value": {
                  "l_upperarm?rotation/z": 45,
                  "l_forearm?rotation/y": -90
                }
              },
              "strict": {
                "summary": "A key that addresses no node, with strict",
                "value": {
                  "tail?rotation/x": 10
                }
              },
              "unknown-property": {
                "summary": "A property that is not a channel",
                "value": {
                  "head?rotation/w": 10
                }
              },
              "dial-values": {
                "summary": "The left hand with the LongArms dial at 1 and the forearm bent -45 degrees, with include=values: the corrective follows the bend and turns the hand",
                "value": {
                  "LongArms?value": 1,
                  "l_forearm?rotation/y": -45
                }
              },
              "dial-by-uri": {
                "summary": "A dial by its URI (in the URL the key's # is %23)",
                "value": {
                  "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms?value": 0.5
                }
              },
              "local": {
                "summary": "The left hand's world and local matrices, the forearm bent -90 degrees (the corrective turns the hand 20 degrees about x)",
                "value": {
                  "l_forearm?rotation/y": -90
                }
              }
            }
          },
          {
            "$ref": "#/components/parameters/IfNoneMatch"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "world transforms, parents before children",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/TransformResult"
                },
                "examples": {
                  "local": {
                    "summary": "The left hand's world and local matrices, the forearm bent -90 degrees (the corrective turns the hand 20 degrees about x)",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [0.0027390523158633876, 0.05226423163382727, 0.9986295347545738, 0.0, -0.29243910380865223, 0.9550187047920428, -0.04917971188326902, 0.0, -0.9562802247019455, -0.29190362037675155, 0.01789995125529776, 0.0, 42.01758254150818, 141.3616807994045, 21.018074325107293, 1.0],
                          "position": [42.01758254150818, 141.3616807994045, 21.018074325107293],
                          "rotation": [0.08634291555843311, -0.6954098973305027, 0.12261952755107114, 0.7027904574557063],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                          "local_matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 0.9396926207859084, 0.3420201433256687, 0.0, 0.0, -0.3420201433256687, 0.9396926207859084, 0.0, 25.0, -1.0, 1.0, 1.0]
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  },
                  "posed-figure": {
                    "summary": "The whole demo figure with the left upper arm raised",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "id": "DemoFigure",
                          "name": "DemoFigure",
                          "type": "figure",
                          "parent": null,
                          "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                          "position": [0.0, 0.0, 0.0],
                          "rotation": [0.0, 0.0, 0.0, 1.0],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        },
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#hip",
                          "id": "hip",
                          "name": "hip",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 100.0, 0.0, 1.0],
                          "position": [0.0, 100.0, 0.0],
                          "rotation": [0.0, 0.0, 0.0, 1.0],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  },
                  "hand": {
                    "summary": "The left hand under two channels",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [-0.035019590135212005, 0.03889319506835546, 0.9986295347545738, 0.0, -0.8820858757056615, 0.46851452893123235, -0.04917971188326902, 0.0, -0.4697852021800364, -0.8825992610226455, 0.01789995125529776, 0.0, 35.55567566167038, 160.23874242869195, 21.018074325107293, 1.0],
                          "position": [35.55567566167038, 160.23874242869195, 21.018074325107293],
                          "rotation": [0.34589229887287815, -0.6094329675631167, 0.38223193628321966, 0.6023692576093418],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  },
                  "two-nodes": {
                    "summary": "Two nodes at rest",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 68.0, 140.0, -3.0, 1.0],
                          "position": [68.0, 140.0, -3.0],
                          "rotation": [0.0, 0.0, 0.0, 1.0],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        },
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#r_hand",
                          "id": "r_hand",
                          "name": "r_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#r_forearm",
                          "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -68.0, 140.0, -3.0, 1.0],
                          "position": [-68.0, 140.0, -3.0],
                          "rotation": [0.0, 0.0, 0.0, 1.0],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  },
                  "dial-values": {
                    "summary": "The left hand with the LongArms dial at 1 and the forearm bent -45 degrees, with include=values: the corrective follows the bend and turns the hand",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [0.707909031035839, 0.015307839032043545, 0.7061377159181264, 0.0, -0.1075442489904518, 0.99044390827646, 0.0863429155584331, 0.0, -0.6980680756824359, -0.13706398003202752, 0.7027904574557061, 0.0, 68.51582537612501, 140.49704453036986, 17.928245368289605, 1.0],
                          "position": [68.51582537612501, 140.49704453036986, 17.928245368289605],
                          "rotation": [0.06056951647419828, -0.3807047477327131, 0.03330734957710912, 0.9221094561883646],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                          "values": {
                            "center_point": [78.0, 140.0, -3.0],
                            "end_point": [88.0, 140.0, -3.0],
                            "orientation": [0.0, 0.0, 0.0],
                            "rotation": [10.0, 0.0, 0.0],
                            "translation": [0.0, 0.0, 0.0],
                            "scale": [1.0, 1.0, 1.0],
                            "general_scale": 1.0
                          }
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": [],
                      "modifiers": [
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms",
                          "name": "LongArms",
                          "figure": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "value": 1.0
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#pJCMForearmBend_L",
                          "name": "pJCMForearmBend_L",
                          "figure": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "value": 0.5
                        }
                      ]
                    }
                  },
                  "dial-by-uri": {
                    "summary": "A dial by its URI (in the URL the key's # is %23)",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 73.0, 140.0, -3.0, 1.0],
                          "position": [73.0, 140.0, -3.0],
                          "rotation": [0.0, 0.0, 0.0, 1.0],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  }
                }
              }
            }
          },
          "304": {
            "description": "the answer has the ETag given in If-None-Match; no body",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            }
          },
          "400": {
            "description": "A malformed request. Codes: `invalid-json`, `json-too-deep`, `invalid-request`, `invalid-uri`, `invalid-channel-key`, `unknown-property`, `invalid-channel-value`, `conflicting-channel-keys`, `invalid-path`, `path-escape`, `invalid-utf8`, `invalid-parameter`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-json", "json-too-deep", "invalid-request", "invalid-uri", "invalid-channel-key", "unknown-property", "invalid-channel-value", "conflicting-channel-keys", "invalid-path", "path-escape", "invalid-utf8", "invalid-parameter"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "hex-time": {
                    "summary": "A time that strtod reads and JSON does not write",
                    "value": {
                      "type": "/problems/invalid-parameter",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-parameter",
                      "detail": "time: \"0x10\" is not a number as JSON writes one (an optional '-', digits, an optional fraction and exponent)",
                      "field": "time",
                      "request_id": "5f0c4d1e2b3a49e8a7c6b5d4e3f2a1b0"
                    }
                  },
                  "unknown-property": {
                    "summary": "A property that is not a channel",
                    "value": {
                      "type": "/problems/unknown-property",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "unknown-property",
                      "detail": "channel key \"head?rotation/w\": property \"rotation/w\" is not one of translation|rotation|scale|center_point|end_point|orientation + /x|/y|/z, scale/general or general_scale",
                      "field": "head?rotation/w",
                      "request_id": "b09e279b88ea65dbceb682ef056c1cb2"
                    }
                  },
                  "nothing": {
                    "summary": "Neither figure nor node",
                    "value": {
                      "type": "/problems/invalid-request",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-request",
                      "detail": "give a figure, nodes, or both",
                      "field": "figure",
                      "request_id": "9b21a527b62639dbc8363c3b04625509"
                    }
                  }
                }
              }
            }
          },
          "404": {
            "description": "A figure, node or pose that is not in the cache. Codes: `file-not-found`, `node-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found", "node-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "missing-pose": {
                    "summary": "A pose preset that is not in the cache",
                    "value": {
                      "type": "/problems/file-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "file-not-found",
                      "detail": "pose: no file /Presets/dsond/Nothing Here.duf in the cache",
                      "field": "pose",
                      "request_id": "633b2df9d38715455d119c8b77afe7e5"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "409": {
            "description": "The answer depends on a node that is not in the cache, or on parents that loop. Codes: `unresolved-parent`, `reference-cycle`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 409
                        },
                        "code": {
                          "enum": ["unresolved-parent", "reference-cycle"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "413": {
            "description": "Past a limit. Codes: `body-too-large`, `too-many-channels`, `too-many-nodes`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 413
                        },
                        "code": {
                          "enum": ["body-too-large", "too-many-channels", "too-many-nodes"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "414": {
            "description": "The file path of a figure, node, pose or channel key is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "422": {
            "description": "Keys that address nothing or formulas on a cycle (both with strict), or a transform that overflows. Codes: `unmatched-channel-keys` (with `unmatched`), `formula-cycle` (with `outputs`: the channels the formulas on the cycle drive), `non-finite-result`, `conform-cycle`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 422
                        },
                        "code": {
                          "enum": ["unmatched-channel-keys", "formula-cycle", "non-finite-result", "conform-cycle"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "strict": {
                    "summary": "A key that addresses no node, with strict",
                    "value": {
                      "type": "/problems/unmatched-channel-keys",
                      "title": "Unprocessable Content",
                      "status": 422,
                      "code": "unmatched-channel-keys",
                      "detail": "1 channel key(s) address no node of the hierarchy, first \"tail?rotation/x\"",
                      "field": "tail?rotation/x",
                      "unmatched": ["tail?rotation/x"],
                      "request_id": "067a3812c3f8e4a7baacc819db7faf95"
                    }
                  }
                }
              }
            }
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy, or the query took longer than --query-timeout; retry. Or dsond is stopping and gave up on the query; retry against another instance. Codes: `cache-busy`, `query-timeout`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "query-timeout", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      },
      "post": {
        "operationId": "postTransforms",
        "summary": "World transforms of nodes under the channel values given",
        "description": "See the README, \"Transform queries\", \"Modifiers, formulas and dials\" and \"The transform contract\".",
        "tags": ["transforms"],
        "parameters": [
          {
            "$ref": "#/components/parameters/IfNoneMatch"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          },
          {
            "$ref": "#/components/parameters/ContentEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "world transforms, parents before children",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "application/json": {
                "schema": {
                  "$ref": "#/components/schemas/TransformResult"
                },
                "examples": {
                  "posed-figure": {
                    "summary": "The whole demo figure with the left upper arm raised",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "id": "DemoFigure",
                          "name": "DemoFigure",
                          "type": "figure",
                          "parent": null,
                          "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                          "position": [0.0, 0.0, 0.0],
                          "rotation": [0.0, 0.0, 0.0, 1.0],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        },
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#hip",
                          "id": "hip",
                          "name": "hip",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 100.0, 0.0, 1.0],
                          "position": [0.0, 100.0, 0.0],
                          "rotation": [0.0, 0.0, 0.0, 1.0],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  },
                  "preset-keys": {
                    "summary": "The head under a pose-preset key and a plain key",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#head",
                          "id": "head",
                          "name": "head",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#neck1",
                          "matrix": [0.9396926207859084, 0.17101007166283433, -0.29619813272602386, 0.0, 0.0, 0.8660254037844387, 0.49999999999999994, 0.0, 0.3420201433256687, -0.46984631039295416, 0.8137976813493738, 0.0, 0.0, 154.1602540378444, 2.8660254037844375, 1.0],
                          "position": [0.0, 154.1602540378444, 2.8660254037844375],
                          "rotation": [0.25488700224417876, 0.16773125949652062, 0.04494345552754777, 0.9512512425641978],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  },
                  "clamped": {
                    "summary": "A value past a clamped limit is held and listed",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [-0.7612071549971353, 0.09230095585080375, 0.6419066916072733, 0.0, -0.13281049156073924, 0.9466529237140958, -0.2936147396759041, 0.0, -0.6347637674856387, -0.30875358390240926, -0.7083404435120558, 0.0, 23.23561347761354, 142.34600208860599, 11.315263751276916, 1.0],
                          "position": [23.23561347761354, 142.34600208860599, 11.315263751276916],
                          "rotation": [0.010958613060334752, -0.9241483271400873, 0.16295228425139036, 0.34536405618017957],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [
                        {
                          "key": "l_forearm?rotation/y",
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "property": "rotation/y",
                          "requested": -900.0,
                          "value": -140.0,
                          "min": -140.0,
                          "max": 10.0
                        }
                      ],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  },
                  "unclamped": {
                    "summary": "The same with clamp false",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [-0.9945218953682732, 0.10452846326765454, 0.0, 0.0, 0.09822462559470585, 0.9345448862875816, -0.3420201433256687, 0.0, -0.035750839988415106, -0.3401465211943725, -0.9396926207859084, 0.0, 18.032424152525515, 142.61868968632308, -5.0, 1.0],
                          "position": [18.032424152525515, 142.61868968632308, -5.0],
                          "rotation": [-0.051540855469359284, -0.9834581082132786, 0.17341019887450623, 0.009088043428043497],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  },
                  "dials": {
                    "summary": "A shape dial by URI and a pose control in the preset form, with include values",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [0.5735764363510459, 0.8191520442889915, 0.0, 0.0, -0.8191520442889915, 0.5735764363510459, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 52.88932820509231, 188.52326694390305, -3.0, 1.0],
                          "position": [52.88932820509231, 188.52326694390305, -3.0],
                          "rotation": [0.0, 0.0, 0.4617486132350338, 0.8870108331782218],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                          "values": {
                            "center_point": [73.0, 140.0, -3.0],
                            "end_point": [83.0, 140.0, -3.0],
                            "orientation": [0.0, 0.0, 0.0],
                            "rotation": [0.0, 0.0, 0.0],
                            "translation": [0.0, 0.0, 0.0],
                            "scale": [1.0, 1.0, 1.0],
                            "general_scale": 1.0
                          }
                        }
                      ],
                      "clamped": [],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": [],
                      "modifiers": [
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms",
                          "name": "LongArms",
                          "figure": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "value": 0.5
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#CTRLArmsUp",
                          "name": "body_ctrl_ArmsUp",
                          "figure": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                          "value": 1.0
                        }
                      ]
                    }
                  },
                  "dial-clamped": {
                    "summary": "A dial past its clamped maximum is held and listed",
                    "value": {
                      "nodes": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf#l_hand",
                          "id": "l_hand",
                          "name": "l_hand",
                          "type": "bone",
                          "parent": "/data/dsond/Demo/DemoFigure.dsf#l_forearm",
                          "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 78.0, 140.0, -3.0, 1.0],
                          "position": [78.0, 140.0, -3.0],
                          "rotation": [0.0, 0.0, 0.0, 1.0],
                          "scale": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
                        }
                      ],
                      "clamped": [
                        {
                          "key": "LongArms?value",
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms",
                          "property": "value",
                          "requested": 5.0,
                          "value": 1.0,
                          "min": 0.0,
                          "max": 1.0
                        }
                      ],
                      "unmatched": [],
                      "files": [
                        {
                          "uri": "/data/dsond/Demo/DemoFigure.dsf",
                          "sha256": "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          "generation": 1
                        },
                        {
                          "uri": "/data/dsond/Demo/Morphs/DemoMorphs.dsf",
                          "sha256": "462fb313c536b5fb09e324ab1431a54a53ad00821bd8513374fd7a36f173f767",
                          "generation": 1
                        }
                      ],
                      "unresolved": [],
                      "warnings": []
                    }
                  }
                }
              }
            }
          },
          "304": {
            "description": "the answer has the ETag given in If-None-Match; no body",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            }
          },
          "400": {
            "description": "A malformed request. Codes: `invalid-json`, `json-too-deep`, `invalid-request`, `invalid-uri`, `invalid-channel-key`, `unknown-property`, `invalid-channel-value`, `conflicting-channel-keys`, `invalid-path`, `path-escape`, `invalid-utf8`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-json", "json-too-deep", "invalid-request", "invalid-uri", "invalid-channel-key", "unknown-property", "invalid-channel-value", "conflicting-channel-keys", "invalid-path", "path-escape", "invalid-utf8"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "not-a-number": {
                    "summary": "A value that is not a number",
                    "value": {
                      "type": "/problems/invalid-channel-value",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-channel-value",
                      "detail": "the value of channel key \"head?rotation/y\" is not a finite number",
                      "field": "head?rotation/y",
                      "request_id": "1aec6c069912ac849f44001df3a50866"
                    }
                  },
                  "conflicting-keys": {
                    "summary": "Two keys for one channel",
                    "value": {
                      "type": "/problems/conflicting-channel-keys",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "conflicting-channel-keys",
                      "detail": "channel keys \"head?rotation/y\" and \"head?rotation/y/value\" address the same channel",
                      "field": "head?rotation/y/value",
                      "request_id": "272c5cf0c9199ebe7b9aa88897b58f37"
                    }
                  },
                  "unknown-member": {
                    "summary": "A member the request does not have",
                    "value": {
                      "type": "/problems/invalid-request",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-request",
                      "detail": "unknown member \"frame\"; expected figure, nodes, channels, clamp, strict, pose, time, include",
                      "field": "frame",
                      "request_id": "ec62c82279249c8ec15998afb0f0e9b6"
                    }
                  },
                  "unknown-include": {
                    "summary": "include knows only \"values\" and \"local\"",
                    "value": {
                      "type": "/problems/invalid-request",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "invalid-request",
                      "detail": "include knows only \"values\" and \"local\"",
                      "field": "include",
                      "request_id": "44706a0f9e8c197a53a680300d64d745"
                    }
                  }
                }
              }
            }
          },
          "404": {
            "description": "A figure, node or pose that is not in the cache. Codes: `file-not-found`, `node-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found", "node-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "missing-file": {
                    "summary": "A figure in a file that is not in the cache",
                    "value": {
                      "type": "/problems/file-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "file-not-found",
                      "detail": "figure: no file /data/dsond/Nothing Here.dsf in the cache",
                      "field": "figure",
                      "request_id": "28338a3c8555cb04f7366cc358b32301"
                    }
                  }
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "409": {
            "description": "The answer depends on a node that is not in the cache, or on parents that loop. Codes: `unresolved-parent`, `reference-cycle`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 409
                        },
                        "code": {
                          "enum": ["unresolved-parent", "reference-cycle"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "413": {
            "description": "Past a limit. Codes: `body-too-large`, `too-many-json-values` (with `offset` and `limit_values`), `parse-too-large` (with `limit_bytes`), `too-many-channels`, `too-many-nodes`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 413
                        },
                        "code": {
                          "enum": ["body-too-large", "too-many-json-values", "parse-too-large", "too-many-channels", "too-many-nodes"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "414": {
            "description": "The file path of a figure, node, pose or channel key is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "415": {
            "$ref": "#/components/responses/UnsupportedMediaType"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          },
          "422": {
            "description": "Keys that address nothing or formulas on a cycle (both with strict), or a transform that overflows. Codes: `unmatched-channel-keys` (with `unmatched`), `formula-cycle` (with `outputs`: the channels the formulas on the cycle drive), `non-finite-result`, `conform-cycle`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 422
                        },
                        "code": {
                          "enum": ["unmatched-channel-keys", "formula-cycle", "non-finite-result", "conform-cycle"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "strict": {
                    "summary": "A key that addresses no node, with strict",
                    "value": {
                      "type": "/problems/unmatched-channel-keys",
                      "title": "Unprocessable Content",
                      "status": 422,
                      "code": "unmatched-channel-keys",
                      "detail": "1 channel key(s) address no node of the hierarchy, first \"tail?rotation/x\"",
                      "field": "tail?rotation/x",
                      "unmatched": ["tail?rotation/x"],
                      "request_id": "89fb5c68ec8ce186ac0cf883336f6d6d"
                    }
                  }
                }
              }
            }
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy, or the query took longer than --query-timeout; retry. Or dsond is stopping and gave up on the query; retry against another instance. Codes: `cache-busy`, `query-timeout`, `draining`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "query-timeout", "draining"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          }
        },
        "requestBody": {
          "required": true,
          "content": {
            "application/json": {
              "schema": {
                "$ref": "#/components/schemas/TransformRequest"
              },
              "examples": {
                "posed-figure": {
                  "summary": "The whole demo figure with the left upper arm raised",
                  "value": {
                    "figure": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                    "channels": {
                      "l_upperarm?rotation/z": 45
                    }
                  }
                },
                "preset-keys": {
                  "summary": "The head under a pose-preset key and a plain key",
                  "value": {
                    "nodes": ["/data/dsond/Demo/DemoFigure.dsf#head"],
                    "channels": {
                      "name://@selection/neck1:?rotation/x/value": 30,
                      "head?rotation/y": 20
                    }
                  }
                },
                "clamped": {
                  "summary": "A value past a clamped limit is held and listed",
                  "value": {
                    "nodes": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"],
                    "channels": {
                      "l_forearm?rotation/y": -900
                    }
                  }
                },
                "unclamped": {
                  "summary": "The same with clamp false",
                  "value": {
                    "nodes": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"],
                    "channels": {
                      "l_forearm?rotation/y": -900
                    },
                    "clamp": false
                  }
                },
                "strict": {
                  "summary": "A key that addresses no node, with strict",
                  "value": {
                    "nodes": ["/data/dsond/Demo/DemoFigure.dsf#head"],
                    "channels": {
                      "tail?rotation/x": 10
                    },
                    "strict": true
                  }
                },
                "not-a-number": {
                  "summary": "A value that is not a number",
                  "value": {
                    "nodes": ["/data/dsond/Demo/DemoFigure.dsf#head"],
                    "channels": {
                      "head?rotation/y": "ninety"
                    }
                  }
                },
                "conflicting-keys": {
                  "summary": "Two keys for one channel",
                  "value": {
                    "nodes": ["/data/dsond/Demo/DemoFigure.dsf#head"],
                    "channels": {
                      "head?rotation/y": 10,
                      "head?rotation/y/value": 20
                    }
                  }
                },
                "unknown-member": {
                  "summary": "A member the request does not have",
                  "value": {
                    "figure": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                    "frame": 3
                  }
                },
                "missing-file": {
                  "summary": "A figure in a file that is not in the cache",
                  "value": {
                    "figure": "/data/dsond/Nothing Here.dsf#Figure"
                  }
                },
                "dials": {
                  "summary": "A shape dial by URI and a pose control in the preset form, with include values",
                  "value": {
                    "nodes": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"],
                    "channels": {
                      "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms?value": 0.5,
                      "name://@selection#body_ctrl_ArmsUp:?value/value": 1
                    },
                    "include": ["values"]
                  }
                },
                "dial-clamped": {
                  "summary": "A dial past its clamped maximum is held and listed",
                  "value": {
                    "nodes": ["/data/dsond/Demo/DemoFigure.dsf#l_hand"],
                    "channels": {
                      "LongArms?value": 5
                    }
                  }
                },
                "unknown-include": {
                  "summary": "include knows only \"values\" and \"local\"",
                  "value": {
                    "figure": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure",
                    "include": ["everything"]
                  }
                }
              }
            }
          }
        }
      },
      "options": {
        "operationId": "optionsV1Transforms",
        "summary": "The route's methods (Allow); a browser's CORS preflight",
        "tags": ["browsers"],
        "parameters": [
          {
            "name": "Origin",
            "in": "header",
            "required": false,
            "description": "a browser's; a preflight from an origin that is not a --cors-origin is refused",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "http://evil.example"
              }
            }
          },
          {
            "name": "Access-Control-Request-Method",
            "in": "header",
            "required": false,
            "description": "with Origin, makes the request a CORS preflight",
            "schema": {
              "type": "string"
            },
            "examples": {
              "foreign-origin": {
                "value": "GET"
              }
            }
          },
          {
            "$ref": "#/components/parameters/AccessControlRequestHeaders"
          }
        ],
        "responses": {
          "204": {
            "$ref": "#/components/responses/Options"
          },
          "403": {
            "$ref": "#/components/responses/PreflightRefused"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    },
    "/v1/transforms.svg": {
      "get": {
        "operationId": "getTransformsSvg",
        "summary": "A picture of the pose: the posed skeleton as SVG",
        "description": "The same parameters as GET /v1/transforms, the same refusals, answered as an SVG picture of the answered nodes (image/svg+xml, 800 x 640): on the left the front view (seen from +z, the way a DAZ figure faces: world x to the right, y up), on the right the side view (seen from -x, the figure's right: world z to the right, y up), in one scale (pixels per cm, the largest that fits both views; `data-scale` on the root) that also fits the figure at its own values, so that pictures of one figure in poses within its own extent share one frame. Each answered node is a `circle.joint` at its world position with `data-uri` (its URI), `data-name` and a `<title>` (name, id, type and position in cm), which browsers show on hover; each is joined to its nearest answered ancestor by a `line.bone` (or `line.link` when that ancestor is not a bone, such as a figure's origin), and a bone with no answered children gets a `line.tip` to its end_point. Text from the files is escaped as XML. The ETag is the transform answer's (its inputs), made different from the JSON answer's.",
        "tags": ["transforms"],
        "parameters": [
          {
            "name": "figure",
            "in": "query",
            "schema": {
              "type": "string"
            },
            "description": "see TransformRequest.figure (a figure, or a scene instance of one)",
            "examples": {
              "svg-figure": {
                "summary": "The demo figure with the left forearm bent -60 degrees",
                "value": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure"
              },
              "svg-dial": {
                "summary": "The demo figure with the pose control body_ctrl_ArmsUp at 1",
                "value": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure"
              },
              "svg-missing-node": {
                "summary": "A figure the file does not have",
                "value": "/data/dsond/Demo/DemoFigure.dsf#tail"
              },
              "svg-unknown-property": {
                "summary": "A property that is not a channel",
                "value": "/data/dsond/Demo/DemoFigure.dsf#DemoFigure"
              }
            }
          },
          {
            "name": "node",
            "in": "query",
            "schema": {
              "type": "array",
              "items": {
                "type": "string"
              }
            },
            "style": "form",
            "explode": true,
            "description": "see TransformRequest.nodes (repeat the parameter)",
            "examples": {
              "svg-nodes": {
                "summary": "Two hands only (no bones between them)",
                "value": ["/data/dsond/Demo/DemoFigure.dsf#l_hand", "/data/dsond/Demo/DemoFigure.dsf#r_hand"]
              }
            }
          },
          {
            "name": "clamp",
            "in": "query",
            "schema": {
              "type": "boolean",
              "default": true
            }
          },
          {
            "name": "strict",
            "in": "query",
            "schema": {
              "type": "boolean",
              "default": false
            }
          },
          {
            "name": "pose",
            "in": "query",
            "schema": {
              "type": "string"
            }
          },
          {
            "name": "time",
            "in": "query",
            "schema": {
              "type": "number",
              "default": 0
            },
            "description": "see TransformRequest.time; written as JSON writes numbers (`0x10`, `inf`, `+1` are 400 invalid-parameter)"
          },
          {
            "name": "include",
            "in": "query",
            "schema": {
              "type": "array",
              "items": {
                "type": "string",
                "enum": ["values", "local"]
              }
            },
            "style": "form",
            "explode": true,
            "description": "`include=values`, `include=local` (both: repeat it): see TransformRequest.include"
          },
          {
            "name": "channels",
            "in": "query",
            "schema": {
              "type": "object",
              "additionalProperties": {
                "type": "number"
              }
            },
            "style": "form",
            "explode": true,
            "description": "channel keys and values, each its own parameter (`l_upperarm?rotation/z=45`); values are written as JSON writes numbers (`0x10`, `inf`, `+1` are 400 invalid-channel-value)",
            "examples": {
              "svg-figure": {
                "summary": "The demo figure with the left forearm bent -60 degrees",
                "value": {
                  "l_forearm?rotation/y": -60
                }
              },
              "svg-dial": {
                "summary": "The demo figure with the pose control body_ctrl_ArmsUp at 1",
                "value": {
                  "body_ctrl_ArmsUp?value": 1
                }
              },
              "svg-unknown-property": {
                "summary": "A property that is not a channel",
                "value": {
                  "head?rotation/w": 10
                }
              }
            }
          },
          {
            "$ref": "#/components/parameters/IfNoneMatch"
          },
          {
            "$ref": "#/components/parameters/RequestId"
          },
          {
            "$ref": "#/components/parameters/AcceptEncoding"
          }
        ],
        "responses": {
          "200": {
            "description": "the picture",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              },
              "Vary": {
                "$ref": "#/components/headers/Vary"
              },
              "Content-Encoding": {
                "$ref": "#/components/headers/Content-Encoding"
              }
            },
            "content": {
              "image/svg+xml": {
                "schema": {
                  "type": "string",
                  "description": "an SVG document (core/svg.h)"
                },
                "examples": {
                  "svg-figure": {
                    "summary": "The demo figure with the left forearm bent -60 degrees",
                    "value": "<svg xmlns=\"http://www.w3.org/2000/svg\""
                  },
                  "svg-nodes": {
                    "summary": "Two hands only (no bones between them)",
                    "value": "<svg xmlns=\"http://www.w3.org/2000/svg\""
                  },
                  "svg-dial": {
                    "summary": "The demo figure with the pose control body_ctrl_ArmsUp at 1",
                    "value": "<svg xmlns=\"http://www.w3.org/2000/svg\""
                  }
                }
              }
            }
          },
          "304": {
            "description": "the answer has the ETag given in If-None-Match; no body",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              },
              "ETag": {
                "$ref": "#/components/headers/ETag"
              }
            }
          },
          "400": {
            "description": "A malformed request. Codes: `invalid-json`, `json-too-deep`, `invalid-request`, `invalid-uri`, `invalid-channel-key`, `unknown-property`, `invalid-channel-value`, `conflicting-channel-keys`, `invalid-path`, `path-escape`, `invalid-utf8`, `invalid-parameter`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 400
                        },
                        "code": {
                          "enum": ["invalid-json", "json-too-deep", "invalid-request", "invalid-uri", "invalid-channel-key", "unknown-property", "invalid-channel-value", "conflicting-channel-keys", "invalid-path", "path-escape", "invalid-utf8", "invalid-parameter"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "svg-unknown-property": {
                    "summary": "A property that is not a channel",
                    "value": {
                      "type": "/problems/unknown-property",
                      "title": "Bad Request",
                      "status": 400,
                      "code": "unknown-property",
                      "detail": "channel key \"head?rotation/w\": property \"rotation/w\" is not one of translation|rotation|scale|center_point|end_point|orientation + /x|/y|/z, scale/general or general_scale",
                      "field": "head?rotation/w",
                      "request_id": "0b1c2d3e4f5a46b7c8d9e0f1a2b3c4d5"
                    }
                  }
                }
              }
            }
          },
          "404": {
            "description": "A figure, node or pose that is not in the cache. Codes: `file-not-found`, `node-not-found`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 404
                        },
                        "code": {
                          "enum": ["file-not-found", "node-not-found"]
                        }
                      }
                    }
                  ]
                },
                "examples": {
                  "svg-missing-node": {
                    "summary": "A figure the file does not have",
                    "value": {
                      "type": "/problems/node-not-found",
                      "title": "Not Found",
                      "status": 404,
                      "code": "node-not-found",
                      "detail": "figure: file /data/dsond/Demo/DemoFigure.dsf has no node \"tail\"",
                      "field": "figure",
                      "request_id": "6a1d2c3b4e5f40718293a4b5c6d7e8f9"
                    }
                  }
                }
              }
            }
          },
          "409": {
            "description": "The answer depends on a node that is not in the cache, or on parents that loop. Codes: `unresolved-parent`, `reference-cycle`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 409
                        },
                        "code": {
                          "enum": ["unresolved-parent", "reference-cycle"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "413": {
            "description": "Past a limit. Codes: `body-too-large`, `too-many-channels`, `too-many-nodes`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 413
                        },
                        "code": {
                          "enum": ["body-too-large", "too-many-channels", "too-many-nodes"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "414": {
            "description": "The file path of a figure, node, pose or channel key is longer than 4,096 bytes. Codes: `path-too-long`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 414
                        },
                        "code": {
                          "enum": ["path-too-long"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "422": {
            "description": "Keys that address nothing or formulas on a cycle (both with strict), or a transform that overflows. Codes: `unmatched-channel-keys` (with `unmatched`), `formula-cycle` (with `outputs`: the channels the formulas on the cycle drive), `non-finite-result`, `conform-cycle`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 422
                        },
                        "code": {
                          "enum": ["unmatched-channel-keys", "formula-cycle", "non-finite-result", "conform-cycle"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "500": {
            "description": "The server failed; nothing changed. Codes: `cache-error`, `cache-open`, `out-of-memory`, `internal`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 500
                        },
                        "code": {
                          "enum": ["cache-error", "cache-open", "out-of-memory", "internal"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "503": {
            "description": "The cache is busy, or the query took longer than --query-timeout; retry. Codes: `cache-busy`, `query-timeout`.",
            "headers": {
              "X-Request-ID": {
                "$ref": "#/components/headers/X-Request-ID"
              }
            },
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {
                      "$ref": "#/components/schemas/Problem"
                    },
                    {
                      "properties": {
                        "status": {
                          "const": 503
                        },
                        "code": {
                          "enum": ["cache-busy", "query-timeout"]
                        }
                      }
                    }
                  ]
                }
              }
            }
          },
          "406": {
            "$ref": "#/components/responses/NotAcceptable"
          },
          "421": {
            "$ref": "#/components/responses/MisdirectedHost"
          }
        }
      }
    }
  },
  "components": {
    "schemas": {
      "ProblemCode": {
        "type": "string",
        "enum": ["invalid-json", "json-too-deep", "truncated-body", "corrupt-body", "inflate-failed", "unsupported-encoding", "empty-body", "missing-asset-id", "invalid-path", "path-escape", "invalid-uri", "invalid-utf8", "invalid-request", "invalid-parameter", "invalid-channel-key", "unknown-property", "invalid-channel-value", "conflicting-channel-keys", "invalid-content-length", "invalid-transfer-encoding", "invalid-content-root", "unreadable-file", "unauthorized", "forbidden", "route-not-found", "file-not-found", "node-not-found", "modifier-not-found", "method-not-allowed", "header-timeout", "body-timeout", "length-required", "scan-running", "no-content-roots", "unresolved-parent", "reference-cycle", "body-too-large", "inflated-too-large", "too-many-json-values", "parse-too-large", "too-many-nodes", "too-many-formulas", "too-many-channels", "path-too-long", "uri-too-long", "headers-too-large", "not-dson", "node-missing-id", "duplicate-node-id", "modifier-missing-id", "duplicate-modifier-id", "parent-cycle", "unknown-parent", "invalid-reference", "invalid-field-type", "invalid-channel", "unknown-rotation-order", "invalid-instance", "invalid-animation", "invalid-formula", "invalid-formula-url", "unknown-formula-operation", "invalid-formula-push", "formula-stack-underflow", "formula-stack-result", "invalid-formula-spline", "formula-too-long", "conform-cycle", "unmatched-channel-keys", "formula-cycle", "non-finite-result", "cache-error", "cache-corrupt", "cache-open", "out-of-memory", "spill-failed", "internal", "unsupported-transfer-encoding", "cache-busy", "query-timeout", "not-ready", "draining", "too-many-connections", "http-version-not-supported", "misdirected-host", "invalid-host", "origin-not-allowed", "not-acceptable", "unsupported-media-type", "unsupported-content-encoding", "precondition-failed", "insufficient-storage", "invalid-header", "read-only", "changes-pruned", "too-many-waiters", "snapshot-busy", "snapshot-failed", "not-an-archive", "corrupt-archive", "too-many-entries", "bundle-too-large", "entry-too-large", "unsupported-compression", "encrypted-entry", "corrupt-entry", "unsupported-entry", "not-dson-extension", "duplicate-path"],
        "description": "Stable problem codes, with the status each comes with:\n\n- `invalid-json` (400): the body is not JSON; `offset`, `line` and `column` say where\n- `json-too-deep` (400): arrays and objects nest deeper than --max-json-depth\n- `truncated-body` (400): a gzip or zlib body ends early\n- `corrupt-body` (400): a gzip or zlib body fails its check\n- `inflate-failed` (400): the inflater gave up on a gzip or zlib body\n- `unsupported-encoding` (400): the body is neither gzip, zlib nor UTF-8 JSON\n- `empty-body` (400): an upload without a body\n- `missing-asset-id` (400): POST /v1/files of a document without asset_info.id\n- `invalid-path` (400): a content path with a NUL or another control character\n- `invalid-path` (400): a content path with a NUL or another control character; a URL with a NUL byte anywhere (raw, or `%00`), or with a `%` not followed by two hex digits in its path (`field` is then the URL path as sent, or the name of the query argument that holds a `%00`)\n- `path-escape` (400): a content path that leaves its root: `..`, an absolute host path, a link outside\n- `invalid-uri` (400): a URI that does not parse or names no node (`field` says which member)\n- `invalid-utf8` (400): text that is not UTF-8 once percent-decoded, refused before anything is stored: a content path (`field` is `path`), an `asset_info.id`, a reference, instance parent or formula url in a document (`field` is its JSON pointer), a URI, channel key or query parameter of a request\n- `invalid-uri` (400): a URI that does not parse or names no node (`field` says which member); in a request (figure, nodes, pose, uri) a `%` not followed by two hex digits does not parse (write `%25`; documents keep such text as written)\n- `invalid-request` (400): a transform request that is not an object, has an unknown or mistyped member, or asks for nothing\n- `invalid-parameter` (400): a query parameter out of range or malformed (`field` names it)\n- `invalid-channel-key` (400): a channel key that does not parse (`field` is the key)\n- `invalid-parameter` (400): a query parameter out of range or malformed, such as a `time` that is not a number as JSON writes one (`field` names it)\n- `invalid-channel-key` (400): a channel key that does not parse, a `%` not followed by two hex digits included (`field` is the key)\n- `unknown-property` (400): a channel key whose property is not a transform channel\n- `invalid-channel-value` (400): a channel value that is not a finite number\n- `invalid-channel-value` (400): a channel value that is not a finite number (in a GET, not a number as JSON writes one: `0x10`, `inf`, `+1` are refused)\n- `conflicting-channel-keys` (400): two keys that address one channel\n- `invalid-content-length` (400): two different Content-Length values, or Content-Length with Transfer-Encoding: the body's length is ambiguous (the connection is closed)\n- `invalid-transfer-encoding` (400): a Transfer-Encoding whose final coding is not chunked, or chunked twice: the body's length cannot be known (the connection is closed)\n- `invalid-header` (400): a header name that is not a token (a space before its colon, say), a header line without a colon, a header value with a NUL byte, a folded header line (obs-fold), or two Authorization headers (`field` names the header; the connection is closed)\n- `invalid-path` (400): a request target with a space or a control byte, or one that does not start with `/` (nor is an absolute `http://` URL or `*`), or a request line with no space at all\n- `invalid-content-root` (400): a content root that is not a readable directory (start-up, dsond ingest)\n- `unauthorized` (401): a write without `Authorization: Bearer` while the server has a token\n- `forbidden` (403): a write with a bearer token that is not the server's\n- `route-not-found` (404): no route has this path; GET / lists them\n- `file-not-found` (404): no file at this content path in the cache (nor under a content root)\n- `node-not-found` (404): the file has no node with this id (or name)\n- `modifier-not-found` (404): the file has no modifier_library entry with this id\n- `method-not-allowed` (405): the path takes other methods, listed in the `Allow` header\n- `header-timeout` (408): the request line and headers did not arrive within --header-timeout of the connection's accept or its previous answer (1 s for a connection beyond --max-connections); the connection is closed\n- `body-timeout` (408): the body averaged less than --min-body-rate bytes/s after its first --header-timeout seconds; the connection is closed\n- `length-required` (411): an upload (PUT or POST of a file) with neither Content-Length nor Transfer-Encoding: chunked\n- `scan-running` (409): POST /v1/scan while a scan runs\n- `no-content-roots` (409): POST /v1/scan without --content-root\n- `unresolved-parent` (409): a parent on the way is not in the cache; `missing` lists the URIs\n- `reference-cycle` (409): parents that loop across files; `cycle` lists them\n- `body-too-large` (413): the body is past --max-body-bytes\n- `inflated-too-large` (413): the inflated body is past --max-inflated-bytes\n- `too-many-json-values` (413): the JSON text holds more values (objects, arrays, strings, numbers, true, false, null; keys do not count) than --max-json-values; `offset` is the byte of the JSON text (after inflation) where the first value past the limit starts, `limit_values` the limit; found before anything is parsed\n- `parse-too-large` (413): parsing the JSON would take more memory than --max-parse-bytes (`limit_bytes`)\n- `too-many-nodes` (413): a file or a query past --max-nodes-per-file / --max-nodes-per-query\n- `too-many-formulas` (413): a file with more formulas (of nodes and modifiers together) than --max-formulas-per-file\n- `too-many-channels` (413): a request with more channel keys than --max-channels-per-request\n- `path-too-long` (414): a content path longer than 4,096 bytes (decoded and normalised; --max-path-bytes) in the URL, an upload's asset_info.id or a URI of the request; 422 when it is a reference inside an uploaded document (parent, source, an instance's url, a modifier's parent)\n- `uri-too-long` (414): a request target (path and query as sent) past 16 KiB (--max-target-bytes)\n- `headers-too-large` (431): a request line and headers past 32 KiB together (--max-head-bytes)\n- `not-dson` (422): JSON that is not a DSON document (no file_version, no asset_info)\n- `node-missing-id` (422): a node_library entry without an id\n- `duplicate-node-id` (422): two nodes of one file with the same id\n- `modifier-missing-id` (422): a modifier_library entry without an id\n- `duplicate-modifier-id` (422): two modifiers of one file with the same id\n- `parent-cycle` (422): parents that loop within one file\n- `parent-cycle` (422): parents that loop within one file: node_library parents, or scene instance parents (`field` is the parent of one on the loop)\n- `unknown-parent` (422): a parent `#id` that the file does not have\n- `invalid-reference` (422): a parent or source that is not a DSON URI\n- `invalid-field-type` (422): a field of the wrong JSON type (`field` is its JSON pointer)\n- `invalid-channel` (422): a transform channel whose id is not x/y/z, or given twice\n- `unknown-rotation-order` (422): a rotation_order that is not a permutation of XYZ\n- `invalid-instance` (422): a scene.nodes entry without id or url, or with malformed overrides\n- `invalid-animation` (422): a scene.animations entry without a url or with bad keys\n- `invalid-formula` (422): a formula that is not an object, without a string output, without operations, or with an unknown stage\n- `invalid-formula-url` (422): a formula output or push url, or an alias target_channel, that does not parse\n- `unknown-formula-operation` (422): a formula operation other than push, add, sub, mult, div, inv, neg and spline_*\n- `invalid-formula-push` (422): a push with neither url nor val, or a val that is neither a number nor a knot\n- `formula-stack-underflow` (422): an operation that pops more numbers than the stack holds (`field` points at it)\n- `formula-stack-result` (422): operations that do not leave exactly one number\n- `invalid-formula-spline` (422): a spline whose count is not a whole number or does not match its knots, or a knot outside a spline\n- `formula-too-long` (422): a formula with more than 1024 operations (--max-formula-operations)\n- `conform-cycle` (422): conform_target followers that follow each other\n- `conform-cycle` (422): conform_target followers that follow each other: at ingest, a scene instance that follows itself or one of its own descendants, or followers that follow each other round (`field` is the conform_target); in a query, followers whose nodes follow each other by name\n- `unmatched-channel-keys` (422): with strict: channel keys that address no node; `unmatched` lists them\n- `formula-cycle` (422): with strict: formulas of the rig on a dependency cycle; `outputs` lists what they drive\n- `non-finite-result` (422): values so large that a transform overflows\n- `cache-error` (500): SQLite failed\n- `cache-corrupt` (500): a stored formula that does not decode; re-ingest the file. Or (GET /v1/files) a content path that is not UTF-8, stored by a dsond that did not check: remove the cache file or rescan\n- `cache-corrupt` (500): a stored formula that does not decode; re-ingest the file\n- `cache-open` (500): the cache file cannot be opened\n- `out-of-memory` (500): memory ran out\n- `out-of-memory` (500): memory ran out (also while parsing an upload; nothing changed, and the daemon goes on)\n- `spill-failed` (500): an ingest's temporary file (where a large file's node texts wait for the store) could not be written or read back; nothing was stored\n- `internal` (500): a bug: the handler gave no answer\n- `unsupported-transfer-encoding` (501): a transfer coding before chunked (gzip, chunked): dsond decodes none; send a gzip body as it is\n- `cache-busy` (503): the cache is locked by another writer; retry\n- `query-timeout` (503): a transform query took longer than --query-timeout (walking the hierarchy, compiling the rig, evaluating); nothing is kept, a retry starts again\n- `not-ready` (503): GET /readyz: the cache did not answer or its schema is behind\n- `draining` (503): GET /readyz after a stop signal: move traffic elsewhere\n- `too-many-connections` (503): the connection is beyond --max-connections; retry after `Retry-After` (GET /healthz is answered all the same)\n- `http-version-not-supported` (505): a request line whose version is not HTTP/1.0 or HTTP/1.1, or that has none (HTTP/0.9)\n- `draining` (503): also any request a stop gave up on when its drain time ran out (an ingest being parsed or stored, a delete, a transform query: a write not yet committed is rolled back, nothing of it is stored), and any request that arrives after that but GET /healthz; retry against another instance\n- `insufficient-storage` (507): the disk under the cache is full (ENOSPC, a quota or a file-size limit); nothing of the write was stored: delete files or free space on the disk, then retry. GET /readyz answers it with 503 until space is back\n- `read-only` (405): a write to a server started --read-only or --follow; write to the writer\n- `changes-pruned` (410): GET /v1/changes with a `since` older than the feed keeps (--max-change-log); `oldest`, `latest` and `cache_id` say what is kept\n- `too-many-waiters` (503): a long poll of GET /v1/changes beyond --max-change-waiters; retry after `Retry-After`, or ask without `wait`\n- `snapshot-busy` (503): GET /v1/snapshot while --max-snapshots copies are being made; retry after `Retry-After`\n- `snapshot-failed` (500): the snapshot could not be copied (the cache's folder not writable, the disk full)\n- `not-an-archive` (400): POST /v1/bundles of a body that is neither a zip, a tar nor a gzip-compressed tar\n- `corrupt-archive` (400): a bundle whose index or headers do not hold (entries that overlap, offsets outside the body, bad tar checksums); `offset` says where\n- `too-many-entries` (413): a bundle with more entries than --max-bundle-entries (`limit_entries`)\n- `bundle-too-large` (413): a bundle whose DSON files declare more bytes together than --max-bundle-inflated-bytes (`limit_bytes`)\n- `entry-too-large` (a bundle file's code): the file extracts past --max-bundle-entry-bytes\n- `unsupported-compression` (a bundle file's code): a zip method other than stored and deflated\n- `encrypted-entry` (a bundle file's code): an encrypted zip entry\n- `corrupt-entry` (a bundle file's code): the file does not extract to its declared size, or fails its CRC-32\n- `unsupported-entry` (a bundle file's code, skipped): a link, a device or a fifo\n- `not-dson-extension` (a bundle file's code, skipped): not a .dsf or .duf\n- `duplicate-path` (a bundle file's code, skipped): a second entry of a content path the bundle has already (case-insensitively); the first one is stored"
      },
      "Problem": {
        "type": "object",
        "required": ["type", "title", "status", "code", "detail", "request_id"],
        "description": "RFC 9457 problem details; a failed request changes nothing.",
        "properties": {
          "type": {
            "type": "string",
            "description": "`/problems/` + code"
          },
          "title": {
            "type": "string"
          },
          "status": {
            "type": "integer"
          },
          "code": {
            "$ref": "#/components/schemas/ProblemCode"
          },
          "detail": {
            "type": "string",
            "description": "one sentence naming the field, key or byte offset"
          },
          "field": {
            "type": "string",
            "description": "a JSON pointer into the document, a request member, a parameter or a channel key"
          },
          "offset": {
            "type": "integer",
            "description": "byte offset in the body"
          },
          "line": {
            "type": "integer"
          },
          "column": {
            "type": "integer"
          },
          "missing": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "unresolved-parent: URIs not in the cache"
          },
          "cycle": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "reference-cycle: the loop"
          },
          "unmatched": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "unmatched-channel-keys"
          },
          "outputs": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "formula-cycle: the channels the formulas on a cycle drive, `URI?property`"
          },
          "request_id": {
            "type": "string"
          },
          "sha256": {
            "anyOf": [
              {
                "type": "string"
              },
              {
                "type": "null"
              }
            ],
            "description": "precondition-failed: the sha256 of the file stored now, null when there is none"
          }
        }
      },
      "Index": {
        "type": "object",
        "required": ["service", "version", "routes"],
        "properties": {
          "service": {
            "const": "dsond"
          },
          "version": {
            "type": "string"
          },
          "routes": {
            "type": "array",
            "items": {
              "type": "string"
            }
          }
        }
      },
      "DsonDocument": {
        "type": "object",
        "description": "A DSON document (file_version, asset_info, node_library, scene...). What is read is listed in the README, \"Ingest\"; everything else is kept verbatim.",
        "properties": {
          "file_version": {
            "type": "string"
          },
          "asset_info": {
            "type": "object",
            "properties": {
              "id": {
                "type": "string"
              },
              "type": {
                "type": "string"
              }
            }
          },
          "node_library": {
            "type": "array",
            "items": {
              "type": "object"
            }
          },
          "scene": {
            "type": "object"
          }
        }
      },
      "UnresolvedReference": {
        "type": "object",
        "required": ["from", "field", "target"],
        "properties": {
          "from": {
            "type": "string",
            "description": "URI of the referencing node"
          },
          "field": {
            "type": "string",
            "description": "`parent`, `source`, or the instance member"
          },
          "target": {
            "type": "string",
            "description": "the reference as written"
          },
          "target_uri": {
            "type": ["string", "null"],
            "description": "the reference resolved to an absolute URI"
          }
        }
      },
      "FileSummary": {
        "type": "object",
        "required": ["uri", "path", "sha256", "bytes", "inflated_bytes", "encoding", "nodes", "modifiers", "formulas", "generation", "ingested_at"],
        "properties": {
          "uri": {
            "type": "string",
            "description": "the file's URI, percent-encoded as DSON writes it"
          },
          "path": {
            "type": "string",
            "description": "the content path, decoded"
          },
          "sha256": {
            "type": "string",
            "pattern": "^[0-9a-f]{64}$"
          },
          "bytes": {
            "type": "integer",
            "minimum": 0,
            "description": "as uploaded"
          },
          "inflated_bytes": {
            "type": "integer",
            "minimum": 0
          },
          "encoding": {
            "type": "string",
            "enum": ["plain", "gzip", "zlib"]
          },
          "file_version": {
            "type": ["string", "null"]
          },
          "asset_id": {
            "type": ["string", "null"],
            "description": "asset_info.id as written"
          },
          "asset_type": {
            "type": ["string", "null"]
          },
          "nodes": {
            "type": "integer",
            "minimum": 0
          },
          "modifiers": {
            "type": "integer",
            "minimum": 0,
            "description": "modifier_library entries"
          },
          "formulas": {
            "type": "integer",
            "minimum": 0,
            "description": "formulas of nodes and modifiers"
          },
          "generation": {
            "type": "integer",
            "minimum": 1,
            "description": "grows by one each time the path gets new bytes"
          },
          "ingested_at": {
            "type": "string",
            "format": "date-time"
          }
        }
      },
      "FileDetail": {
        "allOf": [
          {
            "$ref": "#/components/schemas/FileSummary"
          },
          {
            "type": "object",
            "required": ["unresolved", "unresolved_truncated"],
            "properties": {
              "unresolved": {
                "type": "array",
                "items": {
                  "$ref": "#/components/schemas/UnresolvedReference"
                }
              },
              "unresolved_truncated": {
                "type": "boolean",
                "description": "more than 1000: GET /v1/unresolved pages through them all"
              }
            }
          }
        ]
      },
      "FileList": {
        "type": "object",
        "required": ["files", "next"],
        "properties": {
          "files": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/FileSummary"
            }
          },
          "next": {
            "type": ["string", "null"],
            "description": "the cursor of the next page; null on the last page"
          }
        }
      },
      "IngestResult": {
        "type": "object",
        "required": ["uri", "path", "sha256", "bytes", "status", "nodes", "modifiers", "formulas", "unresolved"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "path": {
            "type": "string"
          },
          "sha256": {
            "type": "string",
            "pattern": "^[0-9a-f]{64}$"
          },
          "bytes": {
            "type": "integer",
            "minimum": 0
          },
          "status": {
            "type": "string",
            "enum": ["created", "replaced", "unchanged"]
          },
          "nodes": {
            "type": "integer",
            "minimum": 0
          },
          "modifiers": {
            "type": "integer",
            "minimum": 0,
            "description": "modifier_library entries"
          },
          "formulas": {
            "type": "integer",
            "minimum": 0,
            "description": "formulas of nodes and modifiers"
          },
          "unresolved": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/UnresolvedReference"
            },
            "description": "references whose target is not in the cache: not an error; they resolve when the target arrives"
          }
        }
      },
      "DeleteResult": {
        "type": "object",
        "required": ["uri", "path", "status", "nodes"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "path": {
            "type": "string"
          },
          "status": {
            "const": "deleted"
          },
          "nodes": {
            "type": "integer",
            "minimum": 0
          }
        }
      },
      "NodeEntry": {
        "type": "object",
        "required": ["uri", "kind", "id", "name", "type"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "kind": {
            "type": "string",
            "enum": ["definition", "instance"],
            "description": "a `node_library` entry, or a scene instance (`scene.nodes`)"
          },
          "file": {
            "type": "string",
            "description": "search answers: the content path of the file that holds it"
          },
          "id": {
            "type": "string",
            "description": "node id, or instance id"
          },
          "name": {
            "type": ["string", "null"],
            "description": "null for an instance that names none"
          },
          "type": {
            "type": ["string", "null"],
            "description": "an instance's is its preview's (null when the scene gives none)"
          },
          "label": {
            "type": ["string", "null"]
          },
          "parent": {
            "type": ["string", "null"],
            "description": "as written"
          },
          "definition": {
            "type": "string",
            "description": "instances: the URI of the definition they instantiate"
          },
          "stand_in": {
            "type": "boolean",
            "description": "instances: the definition is not in the cache (transform answers use the preview)"
          }
        }
      },
      "NodeList": {
        "type": "object",
        "required": ["uri", "path", "nodes", "next"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "path": {
            "type": "string"
          },
          "nodes": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/NodeEntry"
            }
          },
          "next": {
            "type": ["string", "null"],
            "description": "the cursor of the next page; null on the last page"
          }
        }
      },
      "Channel": {
        "type": "object",
        "required": ["base", "present"],
        "description": "the channel object as the file has it (id, label, value, current_value, min, max, clamped, locked...), plus `base` and `present`",
        "properties": {
          "id": {
            "type": "string"
          },
          "value": {
            "type": "number"
          },
          "current_value": {
            "type": "number"
          },
          "min": {
            "type": "number"
          },
          "max": {
            "type": "number"
          },
          "clamped": {
            "type": "boolean"
          },
          "locked": {
            "type": "boolean"
          },
          "base": {
            "type": "number",
            "description": "what a query starts from: current_value, else value, else the default"
          },
          "present": {
            "type": "boolean",
            "description": "whether the file has this channel"
          }
        }
      },
      "ChannelXYZ": {
        "type": "object",
        "required": ["x", "y", "z"],
        "properties": {
          "x": {
            "$ref": "#/components/schemas/Channel"
          },
          "y": {
            "$ref": "#/components/schemas/Channel"
          },
          "z": {
            "$ref": "#/components/schemas/Channel"
          }
        }
      },
      "Node": {
        "type": "object",
        "required": ["uri", "file", "id", "name", "type", "parent", "rotation_order", "effective_inherits_scale", "children", "channels"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "kind": {
            "const": "definition"
          },
          "file": {
            "type": "string"
          },
          "id": {
            "type": "string"
          },
          "name": {
            "type": "string"
          },
          "type": {
            "type": "string"
          },
          "label": {
            "type": ["string", "null"]
          },
          "source": {
            "description": "the resolved source reference, or null",
            "oneOf": [
              {
                "type": "null"
              },
              {
                "type": "object",
                "properties": {
                  "as_written": {
                    "type": "string"
                  },
                  "uri": {
                    "type": ["string", "null"]
                  },
                  "resolved": {
                    "type": "boolean"
                  }
                }
              }
            ]
          },
          "parent": {
            "type": ["string", "null"],
            "description": "the parent's absolute URI"
          },
          "parent_as_written": {
            "type": ["string", "null"]
          },
          "parent_resolved": {
            "type": "boolean"
          },
          "rotation_order": {
            "type": "string",
            "enum": ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
          },
          "inherits_scale": {
            "type": ["boolean", "null"],
            "description": "as written"
          },
          "effective_inherits_scale": {
            "type": ["boolean", "null"],
            "description": "null when it depends on a parent that is not in the cache"
          },
          "children": {
            "type": "array",
            "items": {
              "type": "string"
            }
          },
          "derived": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "nodes whose source is this one"
          },
          "channels": {
            "type": "object",
            "properties": {
              "center_point": {
                "$ref": "#/components/schemas/ChannelXYZ"
              },
              "end_point": {
                "$ref": "#/components/schemas/ChannelXYZ"
              },
              "orientation": {
                "$ref": "#/components/schemas/ChannelXYZ"
              },
              "rotation": {
                "$ref": "#/components/schemas/ChannelXYZ"
              },
              "translation": {
                "$ref": "#/components/schemas/ChannelXYZ"
              },
              "scale": {
                "$ref": "#/components/schemas/ChannelXYZ"
              },
              "general_scale": {
                "$ref": "#/components/schemas/Channel"
              }
            }
          },
          "other_fields": {
            "type": "object",
            "description": "the node's other members, verbatim"
          }
        }
      },
      "NodeInstance": {
        "type": "object",
        "description": "A scene instance (`scene.nodes` of a .duf), as GET /v1/nodes?uri=SCENE%23INSTANCE answers it",
        "required": ["uri", "kind", "file", "id", "definition", "definition_as_written", "stand_in", "parent", "parent_in_place", "overrides", "children"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "kind": {
            "const": "instance"
          },
          "file": {
            "type": "string",
            "description": "the scene's content path"
          },
          "id": {
            "type": "string",
            "description": "the instance id (its own namespace: not the definition's id, not a name)"
          },
          "name": {
            "type": ["string", "null"]
          },
          "label": {
            "type": ["string", "null"]
          },
          "type": {
            "type": ["string", "null"],
            "description": "the preview's type"
          },
          "definition": {
            "type": "string",
            "description": "the URI of the node it instantiates"
          },
          "definition_as_written": {
            "type": "string"
          },
          "stand_in": {
            "type": "boolean",
            "description": "the definition is not in the cache: transform answers use the preview"
          },
          "parent": {
            "type": ["string", "null"],
            "description": "the parent instance's URI"
          },
          "parent_as_written": {
            "type": ["string", "null"]
          },
          "parent_in_place": {
            "type": "boolean"
          },
          "conform_target": {
            "type": ["string", "null"],
            "description": "as written: the instance it follows"
          },
          "rotation_order": {
            "type": ["string", "null"],
            "description": "the instance's override, null when none"
          },
          "inherits_scale": {
            "type": ["boolean", "null"],
            "description": "the instance's override, null when none"
          },
          "preview": {
            "type": ["object", "null"],
            "description": "the stand-in data, verbatim"
          },
          "overrides": {
            "type": "object",
            "description": "the channel overrides, normalised: {\"rotation\": {\"y\": {\"current_value\": -45}}}"
          },
          "children": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "the instances whose parent this is"
          }
        }
      },
      "NodeSearchResult": {
        "type": "object",
        "description": "A page of a search (GET /v1/nodes without uri)",
        "required": ["nodes", "next"],
        "properties": {
          "nodes": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/NodeEntry"
            }
          },
          "next": {
            "type": ["string", "null"],
            "description": "the cursor of the next page; null on the last page"
          }
        }
      },
      "UnresolvedList": {
        "type": "object",
        "required": ["unresolved", "next"],
        "properties": {
          "unresolved": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/UnresolvedReference"
            }
          },
          "next": {
            "type": ["string", "null"],
            "description": "the cursor of the next page; null on the last page"
          }
        }
      },
      "ScanStatus": {
        "type": "object",
        "required": ["state"],
        "properties": {
          "state": {
            "type": "string",
            "enum": ["idle", "walking", "ingesting", "done", "failed", "cancelled"]
          },
          "running": {
            "type": "boolean"
          },
          "files_total": {
            "type": "integer",
            "minimum": 0
          },
          "files_seen": {
            "type": "integer",
            "minimum": 0
          },
          "files_read": {
            "type": "integer",
            "minimum": 0
          },
          "files_ingested": {
            "type": "integer",
            "minimum": 0
          },
          "files_unchanged": {
            "type": "integer",
            "minimum": 0
          },
          "files_failed": {
            "type": "integer",
            "minimum": 0
          },
          "files_dropped": {
            "type": "integer",
            "minimum": 0
          },
          "duplicates": {
            "type": "integer",
            "minimum": 0
          },
          "bytes": {
            "type": "integer",
            "minimum": 0
          },
          "elapsed_seconds": {
            "type": "number"
          },
          "files_per_second": {
            "type": "number"
          },
          "bytes_per_second": {
            "type": "number"
          },
          "eta_seconds": {
            "type": ["number", "null"]
          },
          "failures": {
            "type": "array",
            "items": {
              "type": "object",
              "required": ["code", "detail"],
              "properties": {
                "path": {
                  "type": ["string", "null"]
                },
                "host_path": {
                  "type": ["string", "null"]
                },
                "code": {
                  "$ref": "#/components/schemas/ProblemCode"
                },
                "detail": {
                  "type": "string"
                }
              }
            }
          },
          "duplicate_paths": {
            "type": "array",
            "items": {
              "type": "object"
            }
          },
          "error": {
            "type": "string"
          }
        }
      },
      "TransformRequest": {
        "type": "object",
        "additionalProperties": false,
        "description": "Give `figure`, `nodes`, or both.",
        "properties": {
          "figure": {
            "type": "string",
            "description": "a node URI (`/data/.../Figure.dsf#id`, or a scene instance `FILE.duf#instance_id`): every node of the hierarchy under it, itself included"
          },
          "nodes": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "node URIs: just these (with `figure`, the figure is the context of channel keys)"
          },
          "channels": {
            "type": "object",
            "additionalProperties": {
              "type": "number"
            },
            "description": "KEY: value. A node's channel is `NODE?PROPERTY`, `FILE#ID?PROPERTY` or `name://@selection/NAME:?PROPERTY`; PROPERTY is translation|rotation|scale|center_point|end_point|orientation + /x|/y|/z, or scale/general (general_scale), optionally + /value. A modifier's dial is `MODIFIER?value` (the figure's modifier with that id, else with that name: `LongArms?value`, `body_ctrl_ArmsUp?value`), `FILE#MODIFIER?value` (`/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms?value`) or `name://@selection#NAME:?value/value`, the form pose presets write (NAME is a name, else an id). A value replaces the channel's own value; formulas that drive the channel then add to it or scale it"
          },
          "clamp": {
            "type": "boolean",
            "default": true,
            "description": "hold `clamped` channels to their min/max"
          },
          "strict": {
            "type": "boolean",
            "default": false,
            "description": "422 `unmatched-channel-keys` when a key addresses nothing of the hierarchy, 422 `formula-cycle` when formulas of the rig are on a cycle"
          },
          "pose": {
            "type": "string",
            "description": "a pose preset (.duf with scene.animations) applied before `channels`"
          },
          "time": {
            "type": "number",
            "default": 0,
            "description": "seconds into the preset's animations"
          },
          "include": {
            "type": "array",
            "items": {
              "type": "string",
              "enum": ["values", "local"]
            },
            "description": "`\"values\"`: every answered node also carries `values` (its final channel values) and the answer `modifiers` (the dials whose final value is not 0); every formula of the rig runs then, not only those the transforms need. `\"local\"`: every answered node also carries `local_matrix`, its matrix relative to its parent"
          }
        }
      },
      "NodeTransform": {
        "type": "object",
        "required": ["uri", "id", "name", "type", "parent", "matrix", "position", "rotation", "scale"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "id": {
            "type": "string"
          },
          "name": {
            "type": "string"
          },
          "type": {
            "type": "string"
          },
          "parent": {
            "type": ["string", "null"]
          },
          "matrix": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 16,
            "maxItems": 16,
            "description": "world matrix, 4x4 column-major (elements 12-14 are the position)"
          },
          "position": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 3,
            "maxItems": 3,
            "description": "world position, cm"
          },
          "rotation": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 4,
            "maxItems": 4,
            "description": "world rotation as a unit quaternion x, y, z, w (w >= 0)"
          },
          "scale": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 9,
            "maxItems": 9,
            "description": "world scale matrix, 3x3 column-major"
          },
          "definition": {
            "type": "string",
            "description": "scene instances: the URI they instantiate"
          },
          "stand_in": {
            "type": "boolean",
            "description": "scene instances: answered from the preview, the definition is not in the cache"
          },
          "local_matrix": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 16,
            "maxItems": 16,
            "description": "with `include: [\"local\"]` only: the matrix L relative to the parent (the answer's `parent`), 4x4 column-major like `matrix`, such that parent.matrix x L = matrix (glTF's and three.js's local matrix); for a root it is `matrix`. For a bone composed from its parent it is [S_p^-1 Rl S | center_point - parent's center_point + translation] exactly, Rl = O R O^T its own rotation"
          },
          "values": {
            "$ref": "#/components/schemas/ChannelValues",
            "description": "with `include: [\"values\"]` only"
          }
        }
      },
      "TransformResult": {
        "type": "object",
        "required": ["nodes", "clamped", "unmatched", "files", "unresolved", "warnings"],
        "properties": {
          "nodes": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/NodeTransform"
            },
            "description": "parents before children"
          },
          "clamped": {
            "type": "array",
            "items": {
              "type": "object",
              "required": ["key", "uri", "property", "requested", "value", "min", "max"],
              "properties": {
                "key": {
                  "type": "string"
                },
                "uri": {
                  "type": "string"
                },
                "property": {
                  "type": "string",
                  "description": "`rotation/z`..., or `value` for a dial"
                },
                "requested": {
                  "type": "number"
                },
                "value": {
                  "type": "number"
                },
                "min": {
                  "type": ["number", "null"]
                },
                "max": {
                  "type": ["number", "null"]
                }
              }
            },
            "description": "each supplied value (request or pose) that limits held"
          },
          "unmatched": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "keys that address nothing of the hierarchy (a node it does not have, a dial no modifier of it has)"
          },
          "files": {
            "type": "array",
            "description": "every file the rig was built from (the figure, files parented into it, morph files, files formulas read); the pose preset is not listed, but its sha256 and generation are in the ETag",
            "items": {
              "type": "object",
              "required": ["uri", "sha256", "generation"],
              "properties": {
                "uri": {
                  "type": "string"
                },
                "sha256": {
                  "type": "string"
                },
                "generation": {
                  "type": "integer"
                }
              }
            }
          },
          "unresolved": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "what the answer needed and the cache lacks: the definitions that stand-ins stand for, and inputs of formulas (which then contribute nothing)"
          },
          "warnings": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/TransformWarning"
            },
            "description": "always present; empty when every formula evaluated"
          },
          "modifiers": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/ModifierValue"
            },
            "description": "with `include: [\"values\"]` only: the dials whose final value is not 0, in rig order"
          }
        }
      },
      "ModifierEntry": {
        "type": "object",
        "required": ["uri", "id", "name", "type", "formula_count"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "id": {
            "type": "string"
          },
          "name": {
            "type": "string",
            "description": "falls back to the id"
          },
          "label": {
            "type": ["string", "null"]
          },
          "parent": {
            "type": ["string", "null"],
            "description": "as written"
          },
          "parent_uri": {
            "type": ["string", "null"],
            "description": "the parent resolved against the file: an absolute URI (`name:` kept for the name scheme); null without a parent"
          },
          "type": {
            "type": "string",
            "description": "the channel's type: float (the default), int, bool, alias, or as written"
          },
          "region": {
            "type": ["string", "null"]
          },
          "group": {
            "type": ["string", "null"]
          },
          "formula_count": {
            "type": "integer",
            "minimum": 0
          }
        }
      },
      "ModifierList": {
        "type": "object",
        "required": ["uri", "path", "modifiers", "next"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "path": {
            "type": "string"
          },
          "modifiers": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/ModifierEntry"
            }
          },
          "next": {
            "type": ["string", "null"],
            "description": "the cursor of the next page; null on the last page"
          }
        }
      },
      "ModifierChannel": {
        "type": "object",
        "required": ["id", "type", "value", "current_value", "min", "max", "clamped", "locked", "target_channel", "target_uri"],
        "properties": {
          "id": {
            "type": ["string", "null"],
            "description": "null when the modifier has no channel"
          },
          "type": {
            "type": "string"
          },
          "value": {
            "type": ["number", "null"],
            "description": "bool channels: 1 or 0"
          },
          "current_value": {
            "type": ["number", "null"]
          },
          "min": {
            "type": ["number", "null"]
          },
          "max": {
            "type": ["number", "null"]
          },
          "clamped": {
            "type": "boolean"
          },
          "locked": {
            "type": "boolean"
          },
          "target_channel": {
            "type": ["string", "null"],
            "description": "an alias's target, as written"
          },
          "target_uri": {
            "type": ["string", "null"],
            "description": "the alias's target, normalised"
          }
        }
      },
      "Formula": {
        "type": "object",
        "required": ["output", "stage", "operations", "output_uri", "inputs"],
        "properties": {
          "output": {
            "type": "string",
            "description": "as written"
          },
          "stage": {
            "type": "string",
            "enum": ["sum", "mult"]
          },
          "operations": {
            "type": "array",
            "items": {
              "type": "object"
            },
            "description": "as written"
          },
          "output_uri": {
            "type": "string",
            "description": "the output normalised: [NODE:]FILE#ASSET?PROPERTY with the file always written"
          },
          "inputs": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "each push of a url, normalised, in operation order"
          }
        }
      },
      "Modifier": {
        "type": "object",
        "required": ["uri", "file", "id", "name", "label", "parent", "parent_uri", "channel", "region", "group", "delta_count", "skin_count", "formulas", "drives"],
        "properties": {
          "uri": {
            "type": "string"
          },
          "file": {
            "type": "string",
            "description": "the content path, decoded"
          },
          "id": {
            "type": "string"
          },
          "name": {
            "type": "string"
          },
          "label": {
            "type": ["string", "null"]
          },
          "parent": {
            "type": ["string", "null"],
            "description": "as written"
          },
          "parent_uri": {
            "type": ["string", "null"]
          },
          "channel": {
            "$ref": "#/components/schemas/ModifierChannel"
          },
          "region": {
            "type": ["string", "null"]
          },
          "group": {
            "type": ["string", "null"]
          },
          "delta_count": {
            "type": "integer",
            "minimum": 0,
            "description": "morph deltas (counted, not kept)"
          },
          "skin_count": {
            "type": "integer",
            "minimum": 0,
            "description": "skin binding joints (counted, not kept)"
          },
          "formulas": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/Formula"
            }
          },
          "drives": {
            "type": "array",
            "items": {
              "type": "string"
            },
            "description": "the normalised outputs of its formulas, once each"
          }
        }
      },
      "ChannelValues": {
        "type": "object",
        "description": "a node's final channel values, as the transform used them: the own value (the file's, or the pose's or request's in its place), then what formulas add and multiply, then the limits when clamped (and `clamp`). `end_point` is computed but moves nothing",
        "required": ["center_point", "end_point", "orientation", "rotation", "translation", "scale", "general_scale"],
        "additionalProperties": false,
        "properties": {
          "center_point": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 3,
            "maxItems": 3,
            "description": "cm"
          },
          "end_point": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 3,
            "maxItems": 3,
            "description": "cm"
          },
          "orientation": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 3,
            "maxItems": 3,
            "description": "degrees, XYZ"
          },
          "rotation": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 3,
            "maxItems": 3,
            "description": "degrees, x y z (applied in the node's rotation_order)"
          },
          "translation": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 3,
            "maxItems": 3,
            "description": "cm"
          },
          "scale": {
            "type": "array",
            "items": {
              "type": "number"
            },
            "minItems": 3,
            "maxItems": 3,
            "description": "x y z factors"
          },
          "general_scale": {
            "type": "number"
          }
        }
      },
      "TransformWarning": {
        "type": "object",
        "required": ["code", "output"],
        "properties": {
          "code": {
            "type": "string",
            "enum": ["formula-cycle", "formula-not-finite"],
            "description": "`formula-cycle`: the formulas driving `output` are on a cycle (A drives B drives A) and contribute nothing; listed in every answer about the figure. `formula-not-finite`: a formula driving `output` gave no finite number (a division by zero) and contributes nothing to this answer"
          },
          "output": {
            "type": "string",
            "description": "the channel the formula drives, `URI?property` (`/data/dsond/Demo/DemoFigure.dsf#head?rotation/y`, `/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms?value`)"
          }
        }
      },
      "ModifierValue": {
        "type": "object",
        "required": ["uri", "name", "figure", "value"],
        "properties": {
          "uri": {
            "type": "string",
            "description": "the modifier, `FILE#ID`"
          },
          "name": {
            "type": "string"
          },
          "figure": {
            "type": "string",
            "description": "the figure node whose dial this is: each figure of the answer (two instances of one figure in a scene) has its own"
          },
          "value": {
            "type": "number",
            "description": "the dial's final value"
          }
        }
      },
      "Change": {
        "type": "object",
        "required": [
          "seq",
          "kind",
          "path",
          "uri",
          "sha256",
          "generation",
          "at"
        ],
        "properties": {
          "seq": {
            "type": "integer",
            "minimum": 1,
            "description": "the change's sequence number: only grows, never reused"
          },
          "kind": {
            "enum": [
              "ingest",
              "replace",
              "delete"
            ],
            "description": "ingest: a new file; replace: new bytes at a path already there; delete: the file went (a DELETE, or a scan that no longer finds it)"
          },
          "path": {
            "type": "string",
            "description": "the file's content path"
          },
          "uri": {
            "type": "string",
            "description": "the same, percent-encoded as DSON writes it"
          },
          "sha256": {
            "type": "string",
            "pattern": "^[0-9a-f]{64}$",
            "description": "of the version stored (of the version deleted, for a delete)"
          },
          "generation": {
            "type": "integer",
            "minimum": 1,
            "description": "the file's generation after the change (the deleted version's, for a delete)"
          },
          "at": {
            "type": "string",
            "description": "when it committed, RFC 3339 UTC"
          }
        }
      },
      "ChangeFeed": {
        "type": "object",
        "required": [
          "cache_id",
          "changes",
          "next",
          "latest",
          "oldest"
        ],
        "properties": {
          "cache_id": {
            "type": "string",
            "description": "the cache's random identity, kept by its snapshots; another id behind the same address is another cache (rebuilt), whose numbers start again"
          },
          "changes": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/Change"
            }
          },
          "next": {
            "type": "integer",
            "minimum": 0,
            "description": "the `since` of the next request: the last seq listed, or `since` when none is"
          },
          "latest": {
            "type": "integer",
            "minimum": 0,
            "description": "the newest change made (0: none yet)"
          },
          "oldest": {
            "type": "integer",
            "minimum": 1,
            "description": "the oldest change kept; `since` below oldest - 1 is 410 changes-pruned"
          }
        }
      },
      "BundleFile": {
        "type": "object",
        "required": [
          "name",
          "status"
        ],
        "properties": {
          "name": {
            "type": "string",
            "description": "the entry's name as stored (bytes that are not UTF-8 shown as U+FFFD)"
          },
          "status": {
            "enum": [
              "created",
              "replaced",
              "unchanged",
              "failed",
              "skipped"
            ]
          },
          "path": {
            "type": "string",
            "description": "its content path, when it has one"
          },
          "uri": {
            "type": "string"
          },
          "sha256": {
            "type": "string"
          },
          "bytes": {
            "type": "integer"
          },
          "nodes": {
            "type": "integer"
          },
          "modifiers": {
            "type": "integer"
          },
          "formulas": {
            "type": "integer"
          },
          "unresolved": {
            "type": "integer",
            "description": "its references not in the cache once the whole bundle is stored"
          },
          "code": {
            "$ref": "#/components/schemas/ProblemCode",
            "description": "why it failed or was skipped: skipped not-dson-extension, unsupported-entry (a link or device), duplicate-path; failed invalid-utf8, invalid-path, path-escape, path-too-long (its name), entry-too-large, unsupported-compression, encrypted-entry, corrupt-entry, draining, or what an upload of the file would answer (invalid-json, not-dson, ...)"
          },
          "detail": {
            "type": "string"
          },
          "field": {
            "type": "string",
            "description": "`name` for a name refused, else the JSON pointer in the file"
          },
          "offset": {
            "type": "integer"
          }
        }
      },
      "BundleResult": {
        "type": "object",
        "required": [
          "format",
          "entries",
          "created",
          "replaced",
          "unchanged",
          "failed",
          "skipped",
          "files"
        ],
        "properties": {
          "format": {
            "enum": [
              "zip",
              "tar",
              "tar.gz"
            ]
          },
          "entries": {
            "type": "integer",
            "description": "every entry of the archive, folders included"
          },
          "created": {
            "type": "integer"
          },
          "replaced": {
            "type": "integer"
          },
          "unchanged": {
            "type": "integer"
          },
          "failed": {
            "type": "integer"
          },
          "skipped": {
            "type": "integer"
          },
          "files": {
            "type": "array",
            "items": {
              "$ref": "#/components/schemas/BundleFile"
            }
          }
        }
      }
    },
    "parameters": {
      "Limit": {
        "name": "limit",
        "in": "query",
        "required": false,
        "description": "page size, in decimal digits (no sign, no space)",
        "schema": {
          "type": "integer",
          "minimum": 1,
          "maximum": 1000,
          "default": 100
        }
      },
      "Cursor": {
        "name": "cursor",
        "in": "query",
        "required": false,
        "description": "the `next` of the previous page; absent or empty: the first page",
        "schema": {
          "type": "string"
        }
      },
      "ContentPath": {
        "name": "path",
        "in": "path",
        "required": true,
        "description": "The content path without its leading `/` (`data/dsond/Demo/DemoFigure.dsf`). It spans segments: `/` goes as is (or as `%2F`); other reserved characters are percent-encoded (`Copy%20of%20Demo.dsf`, `Jacket%20%231.dsf`). Matched case-insensitively.",
        "schema": {
          "type": "string"
        },
        "x-dsond-spans-segments": true
      },
      "RequestId": {
        "name": "X-Request-ID",
        "in": "header",
        "required": false,
        "description": "echoed when it is 1-64 characters of [A-Za-z0-9._-]; otherwise the server makes one",
        "schema": {
          "type": "string",
          "pattern": "^[A-Za-z0-9._-]{1,64}$"
        }
      },
      "IfNoneMatch": {
        "name": "If-None-Match",
        "in": "header",
        "required": false,
        "description": "an ETag of an earlier answer: 304 without a body when the answer is the same",
        "schema": {
          "type": "string"
        }
      },
      "AcceptEncoding": {
        "name": "Accept-Encoding",
        "in": "header",
        "required": false,
        "description": "gzip, x-gzip, deflate, identity, * with q-values: answers of 1 KiB or more come compressed when a coding is acceptable; refusing identity and both codings is 406 `not-acceptable`",
        "schema": {
          "type": "string"
        }
      },
      "Origin": {
        "name": "Origin",
        "in": "header",
        "required": false,
        "description": "sent by browsers; a --cors-origin gets CORS headers, any other origin may read (without them) but not write",
        "schema": {
          "type": "string"
        }
      },
      "ContentEncoding": {
        "name": "Content-Encoding",
        "in": "header",
        "required": false,
        "description": "identity, gzip, x-gzip or deflate, one coding; others are 415 `unsupported-content-encoding`. The body's bytes decide how it decodes",
        "schema": {
          "type": "string"
        }
      },
      "AccessControlRequestMethod": {
        "name": "Access-Control-Request-Method",
        "in": "header",
        "required": false,
        "description": "with Origin, makes the request a CORS preflight",
        "schema": {
          "type": "string"
        }
      },
      "AccessControlRequestHeaders": {
        "name": "Access-Control-Request-Headers",
        "in": "header",
        "required": false,
        "description": "the headers the preflighted request will have",
        "schema": {
          "type": "string"
        }
      },
      "Since": {
        "name": "since",
        "in": "query",
        "required": false,
        "description": "a sequence number: the changes after it (the previous answer's `next`; 0, the default, from the beginning), in decimal digits",
        "schema": {
          "type": "integer",
          "minimum": 0,
          "default": 0
        },
        "examples": {
          "from-the-start": {
            "value": 0
          },
          "long-poll": {
            "value": 2
          },
          "bad-since": {
            "value": "-1"
          }
        }
      },
      "Wait": {
        "name": "wait",
        "in": "query",
        "required": false,
        "description": "whole seconds to wait for a change when there is none after `since` (a long poll); cut to --max-changes-wait (30 by default); 0, the default, answers at once",
        "schema": {
          "type": "integer",
          "minimum": 0,
          "default": 0
        },
        "examples": {
          "long-poll": {
            "value": 1
          }
        }
      }
    },
    "headers": {
      "X-Request-ID": {
        "description": "the request's id (the caller's, or a generated one); also in problem bodies and the log",
        "required": true,
        "schema": {
          "type": "string"
        }
      },
      "ETag": {
        "description": "a strong validator, quoted; send it back in If-None-Match. File metadata, node and modifier answers: the SHA-256 of the body. Transform answers: the SHA-256 of what the answer is computed from (this build of dsond, the request as written, and the sha256 and generation of every input file, the pose preset's included), so equal tags mean equal answers without the answer being hashed; it changes when any input file gets new bytes, and differs between builds. A compressed answer's tag is that hash followed by `-gzip` or `-deflate`. The answer of a write (PUT, POST /v1/files): the stored file's sha256, what If-Match compares",
        "schema": {
          "type": "string"
        }
      },
      "WWW-Authenticate": {
        "description": "`Bearer realm=\"dsond\"`",
        "schema": {
          "type": "string"
        }
      },
      "Vary": {
        "description": "`Accept-Encoding` (the coding of any answer depends on it), preceded by `Accept` on GET / (a browser gets the page, others the JSON index), and followed by `Origin` when the server has --cors-origin",
        "schema": {
          "type": "string"
        }
      },
      "Content-Encoding": {
        "description": "`gzip` or `deflate` (zlib) when the answer is compressed; absent for identity",
        "schema": {
          "type": "string",
          "enum": ["gzip", "deflate"]
        }
      },
      "Location": {
        "description": "where the created file is: `/v1/files` followed by its content path, percent-encoded",
        "required": true,
        "schema": {
          "type": "string"
        }
      },
      "ScanLocation": {
        "description": "the scan's status, which GET answers while it runs and after: always `/v1/scan`",
        "required": true,
        "schema": {
          "type": "string",
          "const": "/v1/scan"
        }
      },
      "Allow": {
        "description": "the methods of the route, HEAD and OPTIONS included",
        "required": true,
        "schema": {
          "type": "string"
        }
      },
      "Access-Control-Allow-Origin": {
        "description": "the request's Origin, when it is a --cors-origin",
        "schema": {
          "type": "string"
        }
      },
      "Access-Control-Expose-Headers": {
        "description": "ETag, Location, X-Request-ID, Allow, Retry-After, WWW-Authenticate (to a --cors-origin)",
        "schema": {
          "type": "string"
        }
      },
      "Access-Control-Allow-Methods": {
        "description": "a preflight's answer: what Allow says",
        "schema": {
          "type": "string"
        }
      },
      "Access-Control-Allow-Headers": {
        "description": "a preflight's answer: Authorization, Content-Type, Content-Encoding, If-Match, If-None-Match, X-Request-ID",
        "schema": {
          "type": "string"
        }
      },
      "Access-Control-Max-Age": {
        "description": "a preflight's answer: 600 (seconds)",
        "schema": {
          "type": "string"
        }
      }
    },
    "securitySchemes": {
      "bearerToken": {
        "type": "http",
        "scheme": "bearer",
        "description": "The first line of the file given to --token-file (DSOND_TOKEN_FILE). Without one, a loopback server takes writes from anyone."
      }
    },
    "responses": {
      "NotAcceptable": {
        "description": "`Accept` excludes what the route answers (application/json; text/plain for /metrics), or `Accept-Encoding` refuses identity and allows neither gzip nor deflate. Codes: `not-acceptable`.",
        "headers": {
          "X-Request-ID": {
            "$ref": "#/components/headers/X-Request-ID"
          }
        },
        "content": {
          "application/problem+json": {
            "schema": {
              "allOf": [
                {
                  "$ref": "#/components/schemas/Problem"
                },
                {
                  "properties": {
                    "status": {
                      "const": 406
                    },
                    "code": {
                      "enum": ["not-acceptable"]
                    }
                  }
                }
              ]
            }
          }
        }
      },
      "MisdirectedHost": {
        "description": "`Host` is not a name dsond answers to: on a loopback --listen, localhost, a loopback address, the --listen host and the --allowed-host names; elsewhere the --allowed-host names and IP addresses, when --allowed-host is given. Codes: `misdirected-host`.",
        "headers": {
          "X-Request-ID": {
            "$ref": "#/components/headers/X-Request-ID"
          }
        },
        "content": {
          "application/problem+json": {
            "schema": {
              "allOf": [
                {
                  "$ref": "#/components/schemas/Problem"
                },
                {
                  "properties": {
                    "status": {
                      "const": 421
                    },
                    "code": {
                      "enum": ["misdirected-host"]
                    }
                  }
                }
              ]
            }
          }
        }
      },
      "UnsupportedMediaType": {
        "description": "A write's Content-Type is not one of the upload kinds (application/json, application/gzip, application/x-gzip, application/zlib, application/octet-stream; none is fine), or the body's Content-Encoding is not identity, gzip, x-gzip or deflate. Codes: `unsupported-media-type`, `unsupported-content-encoding`.",
        "headers": {
          "X-Request-ID": {
            "$ref": "#/components/headers/X-Request-ID"
          }
        },
        "content": {
          "application/problem+json": {
            "schema": {
              "allOf": [
                {
                  "$ref": "#/components/schemas/Problem"
                },
                {
                  "properties": {
                    "status": {
                      "const": 415
                    },
                    "code": {
                      "enum": ["unsupported-media-type", "unsupported-content-encoding"]
                    }
                  }
                }
              ]
            }
          }
        }
      },
      "Options": {
        "description": "The route's methods. To a preflight from a --cors-origin, also what it may send (Access-Control-Allow-Methods, -Headers, -Max-Age) and Access-Control-Allow-Origin.",
        "headers": {
          "Allow": {
            "$ref": "#/components/headers/Allow"
          },
          "X-Request-ID": {
            "$ref": "#/components/headers/X-Request-ID"
          },
          "Access-Control-Allow-Origin": {
            "$ref": "#/components/headers/Access-Control-Allow-Origin"
          },
          "Access-Control-Allow-Methods": {
            "$ref": "#/components/headers/Access-Control-Allow-Methods"
          },
          "Access-Control-Allow-Headers": {
            "$ref": "#/components/headers/Access-Control-Allow-Headers"
          },
          "Access-Control-Max-Age": {
            "$ref": "#/components/headers/Access-Control-Max-Age"
          },
          "Vary": {
            "$ref": "#/components/headers/Vary"
          }
        }
      },
      "PreflightRefused": {
        "description": "A CORS preflight from an origin that is not a --cors-origin. Codes: `origin-not-allowed`.",
        "headers": {
          "X-Request-ID": {
            "$ref": "#/components/headers/X-Request-ID"
          },
          "Allow": {
            "$ref": "#/components/headers/Allow"
          }
        },
        "content": {
          "application/problem+json": {
            "schema": {
              "allOf": [
                {
                  "$ref": "#/components/schemas/Problem"
                },
                {
                  "properties": {
                    "status": {
                      "const": 403
                    },
                    "code": {
                      "enum": ["origin-not-allowed"]
                    }
                  }
                }
              ]
            },
            "examples": {
              "foreign-origin": {
                "summary": "A page of another origin asks before a request",
                "value": {
                  "type": "/problems/origin-not-allowed",
                  "title": "Forbidden",
                  "status": 403,
                  "code": "origin-not-allowed",
                  "detail": "pages of this origin may not call dsond; an operator allows one with --cors-origin ORIGIN",
                  "request_id": "5b0f8a3c2d7e4f1a9b6c0d2e4f6a8b0c"
                }
              }
            }
          }
        }
      }
    }
  }
}
