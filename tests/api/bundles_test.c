/*
 * bundles_test: POST /v1/bundles against a real dsond.
 *
 *   the demo package (deploy/demo/DemoPackage.zip, a DAZ-style zip) stores its
 *   four files, which then answer queries as uploads of them would; the same
 *   bundle again is unchanged file by file; archives by Info-ZIP and GNU tar
 *   (zip64, data descriptors, gnu, pax, gzipped ustar; a Content/ tree or a
 *   bare data/ tree) store the same files
 *   a hostile zip: the good file is stored, every unsafe name (.., absolute,
 *   a drive letter, not UTF-8) and the broken file fail alone with their
 *   codes, and nothing of them is in the cache
 *   refused whole (nothing changes): not an archive, a damaged one, more
 *   entries than --max-bundle-entries, more DSON bytes than
 *   --max-bundle-inflated-bytes; an entry past --max-bundle-entry-bytes fails
 *   alone; the token is needed; a read-only server answers 405; chunked
 *   bodies are read; the log has a line per file
 */
#define _GNU_SOURCE
#include <curl/curl.h>
#include <jansson.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

/* What a bundle upload is labelled as. */
static const char *const zip_type[] = {"Content-Type: application/zip", NULL};

#define PACKAGE  "deploy/demo/DemoPackage.zip"
#define FIXTURES "tests/fixtures/bundles/"

static char *read_or_fail(const char *path, size_t *len)
{
    char *data = harness_read_file(path, len);
    if (data == NULL)
        harness_fail(__FILE__, __LINE__, "cannot read %s", path);
    return data;
}

/* POSTs the file at `path` to /v1/bundles with `headers` (may be NULL). */
static void post_bundle(const struct api_server *s, const char *path, const char *const *headers,
                        struct api_response *r)
{
    size_t len = 0;
    char *body = read_or_fail(path, &len);
    const char *const octets[] = {"Content-Type: application/zip", NULL};
    api_request(s, "POST", "/v1/bundles", body != NULL ? body : "", len,
                headers != NULL ? headers : octets, r);
    free(body);
}

static const json_t *item_named(const json_t *answer, const char *name)
{
    size_t i;
    json_t *item;
    json_array_foreach(json_object_get(answer, "files"), i, item)
    {
        const char *n = api_json_str(item, "name");
        if (n != NULL && strcmp(n, name) == 0)
            return item;
    }
    return NULL;
}

#define CHECK_ITEM(answer, name, status, code) check_item(answer, name, status, code, __LINE__)
static void check_item(const json_t *answer, const char *name, const char *status, const char *code,
                       int line)
{
    const json_t *item = item_named(answer, name);
    const char *got = item != NULL ? api_json_str(item, "status") : NULL;
    const char *got_code = item != NULL ? api_json_str(item, "code") : NULL;
    if (got == NULL || strcmp(got, status) != 0 ||
        (code != NULL && (got_code == NULL || strcmp(got_code, code) != 0)) ||
        (code == NULL && got_code != NULL)) {
        char *text = item != NULL ? json_dumps(item, JSON_COMPACT) : strdup("(absent)");
        harness_fail(__FILE__, line, "%s: %s, expected %s %s", name, text, status,
                     code != NULL ? code : "");
        free(text);
    }
}

static long long counter(const json_t *answer, const char *name)
{
    return (long long)json_integer_value(json_object_get(answer, name));
}

/* The file list of the server, as text (new), to see that nothing changed. */
static char *file_list(const struct api_server *s)
{
    struct api_response r;
    api_get(s, "/v1/files?limit=1000", &r);
    char *text = json_dumps(json_object_get(r.json, "files"), JSON_COMPACT);
    api_response_free(&r);
    return text != NULL ? text : strdup("");
}

TEST(the_demo_package_stores_its_files_which_then_answer_queries)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    struct api_response r;
    post_bundle(&s, PACKAGE, NULL, &r);
    CHECK_MSG(r.status == 200, "%s", api_describe(&r));
    CHECK_STR(r.content_type, "application/json");
    CHECK_STR(api_json_str(r.json, "format"), "zip");
    CHECK_INT(counter(r.json, "entries"), 5);
    CHECK_INT(counter(r.json, "created"), 4);
    CHECK_INT(counter(r.json, "skipped"), 1);
    CHECK_INT(counter(r.json, "failed"), 0);
    CHECK_ITEM(r.json, "Manifest.dsx", "skipped", "not-dson-extension");
    CHECK_ITEM(r.json, "Content/data/dsond/Demo/DemoFigure.dsf", "created", NULL);
    const json_t *figure = item_named(r.json, "Content/data/dsond/Demo/DemoFigure.dsf");
    CHECK_STR(api_json_str(figure, "path"), "/data/dsond/Demo/DemoFigure.dsf");
    CHECK_INT(api_json_num(figure, "nodes"), 22);
    CHECK_INT(api_json_num(figure, "bytes"), 54519);
    /* The scene's definitions came in the same bundle: none left unresolved. */
    CHECK_INT(api_json_num(item_named(r.json, "Content/Scenes/dsond/DemoScene.duf"), "unresolved"),
              0);
    api_response_free(&r);

    /* What was stored is what an upload stores: the README's queries. */
    api_post_text(&s, "/v1/transforms",
                  "{\"nodes\": [\"/data/dsond/Demo/DemoFigure.dsf#l_hand\"], "
                  "\"channels\": {\"LongArms?value\": 1}}",
                  &r);
    CHECK_MSG(r.status == 200, "%s", api_describe(&r));
    json_t *position =
        api_json_path(json_array_get(json_object_get(r.json, "nodes"), 0), "position");
    CHECK_NEAR(api_json_at(position, 0), 78.0, 1e-9); /* the morph file was stored too */
    api_response_free(&r);
    api_get(&s, "/v1/transforms?figure=/Scenes/dsond/DemoScene.duf%23DemoFigure-1", &r);
    CHECK_MSG(r.status == 200, "%s", api_describe(&r));
    api_response_free(&r);

    /* Again: unchanged, file by file. */
    post_bundle(&s, PACKAGE, NULL, &r);
    CHECK_INT(r.status, 200);
    CHECK_INT(counter(r.json, "unchanged"), 4);
    CHECK_INT(counter(r.json, "created"), 0);
    api_response_free(&r);
    /* One log line per file. */
    CHECK_INT(api_server_stop(&s), 0);
    char *log = harness_read_file(s.out_log, NULL);
    size_t lines = 0;
    for (const char *at = log; at != NULL && (at = strstr(at, "\"msg\":\"file ingested\"")); at++)
        lines++;
    CHECK_INT(lines, 8);
    CHECK(log != NULL && strstr(log, "\"msg\":\"bundle ingested\"") != NULL);
    free(log);
    api_server_cleanup(&s);
}

TEST(archives_by_real_tools_store_the_same_files)
{
    static const char *const files[] = {"tree.zip", "stream.zip", "zip64.zip",    "links.zip",
                                        "gnu.tar",  "pax.tar",    "ustar.tar.gz", "data.tar"};
    static const char *const formats[] = {"zip", "zip", "zip",    "zip",
                                          "tar", "tar", "tar.gz", "tar"};
    char *first = NULL;
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        struct api_server s;
        if (api_server_start(&s, NULL) != 0)
            return;
        char path[256];
        snprintf(path, sizeof path, FIXTURES "%s", files[i]);
        struct api_response r;
        post_bundle(&s, path, NULL, &r);
        CHECK_MSG(r.status == 200, "%s: %s", files[i], api_describe(&r));
        CHECK_STR(api_json_str(r.json, "format"), formats[i]);
        CHECK_MSG(counter(r.json, "created") == 3, "%s: %lld created", files[i],
                  counter(r.json, "created"));
        /* data.tar is the bare data/ tree, without Content/ or the textures. */
        if (strcmp(files[i], "data.tar") != 0)
            CHECK_ITEM(r.json, "Content/Runtime/Textures/skin.jpg", "skipped",
                       "not-dson-extension");
        else
            CHECK_ITEM(r.json, "data/Bundle Co/Fig.dsf", "created", NULL);
        if (strcmp(files[i], "links.zip") == 0)
            CHECK_ITEM(r.json, "Content/data/Bundle Co/Link.dsf", "skipped", "unsupported-entry");
        api_response_free(&r);
        /* The same paths and bytes whatever the archive. */
        api_get(&s, "/v1/files?limit=1000", &r);
        json_t *list = json_object_get(r.json, "files");
        struct strings_of {
            char text[4096];
        } digest = {""};
        size_t k;
        json_t *file;
        json_array_foreach(list, k, file)
        {
            size_t used = strlen(digest.text);
            snprintf(digest.text + used, sizeof digest.text - used, "%s %s\n",
                     api_json_str(file, "path"), api_json_str(file, "sha256"));
        }
        api_response_free(&r);
        if (first == NULL)
            first = strdup(digest.text);
        else
            CHECK_MSG(strcmp(first, digest.text) == 0, "%s stored\n%s\nwhere tree.zip stored\n%s",
                      files[i], digest.text, first);
        api_server_cleanup(&s);
    }
    free(first);
}

TEST(unsafe_names_and_broken_files_fail_alone)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    struct api_response r;
    post_bundle(&s, FIXTURES "hostile.zip", NULL, &r);
    CHECK_MSG(r.status == 200, "%s", api_describe(&r));
    CHECK_ITEM(r.json, "Content/data/Hostile/Good.dsf", "created", NULL);
    CHECK_ITEM(r.json, "../escape.dsf", "failed", "path-escape");
    CHECK_ITEM(r.json, "/absolute.dsf", "failed", "path-escape");
    CHECK_ITEM(r.json, "C:/drive.dsf", "failed", "path-escape");
    /* The name as stored, its bad bytes shown as U+FFFD. */
    CHECK_ITEM(r.json,
               "Content/data/Hostile/\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd"
               "\xef\xbf\xbd\xef\xbf\xbd.dsf",
               "failed", "invalid-utf8");
    CHECK_ITEM(r.json, "Content/data/Hostile/Broken.dsf", "failed", "invalid-json");
    CHECK_STR(api_json_str(item_named(r.json, "../escape.dsf"), "field"), "name");
    CHECK(json_is_integer(
        json_object_get(item_named(r.json, "Content/data/Hostile/Broken.dsf"), "offset")));
    CHECK_INT(counter(r.json, "created"), 1);
    CHECK_INT(counter(r.json, "failed"), 5);
    api_response_free(&r);
    char *list = file_list(&s);
    CHECK_MSG(strstr(list, "/data/Hostile/Good.dsf") != NULL && strstr(list, "escape") == NULL &&
                  strstr(list, "absolute") == NULL && strstr(list, "drive") == NULL &&
                  strstr(list, "Broken") == NULL,
              "files: %s", list);
    free(list);
    api_server_cleanup(&s);
}

TEST(refused_bundles_change_nothing)
{
    static const char *const args[] = {"--max-bundle-entries", "4", NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0)
        return;
    struct api_response r;
    post_bundle(&s, FIXTURES "hostile.zip", NULL, &r); /* 6 entries, past 4 */
    CHECK_INT(r.status, 413);
    CHECK_STR(api_json_str(r.json, "code"), "too-many-entries");
    CHECK_INT(api_json_num(r.json, "limit_entries"), 4);
    api_response_free(&r);
    char *before = file_list(&s);
    CHECK_STR(before, "[]");
    /* Not an archive: a DSON file, gzip or not. */
    post_bundle(&s, "deploy/demo/DemoFigure.dsf", NULL, &r);
    CHECK_INT(r.status, 400);
    CHECK_STR(api_json_str(r.json, "code"), "not-an-archive");
    api_response_free(&r);
    /* A damaged zip: its last bytes cut. */
    size_t len = 0;
    char *zip = read_or_fail(PACKAGE, &len);
    api_request(&s, "POST", "/v1/bundles", zip, len - 30, zip_type, &r);
    CHECK_INT(r.status, 400);
    CHECK_STR(api_json_str(r.json, "code"), "corrupt-archive");
    CHECK(json_is_integer(json_object_get(r.json, "offset")));
    api_response_free(&r);
    api_request(&s, "POST", "/v1/bundles", "", 0, zip_type, &r);
    CHECK_INT(r.status, 400);
    CHECK_STR(api_json_str(r.json, "code"), "empty-body");
    api_response_free(&r);
    char *after = file_list(&s);
    CHECK_STR(after, before);
    free(after);
    free(before);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);

    /* Together past --max-bundle-inflated-bytes: nothing; one entry past
     * --max-bundle-entry-bytes: that one alone. */
    static const char *const small[] = {"--max-bundle-inflated-bytes", "60000", NULL};
    if (api_server_start(&s, small) != 0) {
        free(zip);
        return;
    }
    api_request(&s, "POST", "/v1/bundles", zip, len, zip_type, &r);
    CHECK_INT(r.status, 413);
    CHECK_STR(api_json_str(r.json, "code"), "bundle-too-large");
    CHECK_INT(api_json_num(r.json, "limit_bytes"), 60000);
    api_response_free(&r);
    before = file_list(&s);
    CHECK_STR(before, "[]");
    free(before);
    api_server_cleanup(&s);
    static const char *const entry[] = {"--max-bundle-entry-bytes", "50000", NULL};
    if (api_server_start(&s, entry) != 0) {
        free(zip);
        return;
    }
    api_request(&s, "POST", "/v1/bundles", zip, len, zip_type, &r);
    CHECK_INT(r.status, 200);
    CHECK_ITEM(r.json, "Content/data/dsond/Demo/DemoFigure.dsf", "failed", "entry-too-large");
    CHECK_ITEM(r.json, "Content/data/dsond/Demo/Morphs/DemoMorphs.dsf", "created", NULL);
    api_response_free(&r);
    api_server_cleanup(&s);
    free(zip);
}

TEST(bundles_need_the_token_a_length_and_a_writing_server)
{
    char dir[256], token[320];
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, sizeof dir, "%s/dsond-bundles-XXXXXX", tmp != NULL && tmp[0] ? tmp : "/tmp");
    CHECK(mkdtemp(dir) != NULL);
    snprintf(token, sizeof token, "%s/token", dir);
    FILE *f = fopen(token, "w");
    fputs("bundle-token\n", f);
    fclose(f);
    const char *const args[] = {"--token-file", token, NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0)
        return;
    struct api_response r;
    post_bundle(&s, PACKAGE, NULL, &r);
    CHECK_INT(r.status, 401);
    CHECK_STR(api_json_str(r.json, "code"), "unauthorized");
    api_response_free(&r);
    const char *const wrong[] = {"Authorization: Bearer nope", "Content-Type: application/zip",
                                 NULL};
    post_bundle(&s, PACKAGE, wrong, &r);
    CHECK_INT(r.status, 403);
    api_response_free(&r);
    /* Chunked, with the token. */
    const char *const chunked[] = {"Authorization: Bearer bundle-token",
                                   "Transfer-Encoding: chunked", "Content-Type: application/zip",
                                   NULL};
    post_bundle(&s, PACKAGE, chunked, &r);
    CHECK_MSG(r.status == 200 && counter(r.json, "created") == 4, "%s", api_describe(&r));
    api_response_free(&r);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);

    /* A read-only server has no bundles to take, token or not. */
    struct api_server writer;
    if (api_server_start(&writer, NULL) != 0)
        return;
    CHECK_INT(api_server_stop(&writer), 0);
    const char *const read_only[] = {"--read-only", "--token-file", token, NULL};
    struct api_server reader;
    memset(&reader, 0, sizeof reader);
    snprintf(reader.dir, sizeof reader.dir, "%s", writer.dir);
    snprintf(reader.db, sizeof reader.db, "%s", writer.db);
    for (int i = 0; read_only[i] != NULL; i++)
        reader.args[reader.arg_count++] = strdup(read_only[i]);
    if (api_server_restart(&reader) == 0) {
        const char *const good[] = {"Authorization: Bearer bundle-token",
                                    "Content-Type: application/zip", NULL};
        post_bundle(&reader, PACKAGE, good, &r);
        CHECK_INT(r.status, 405);
        CHECK_STR(api_json_str(r.json, "code"), "read-only");
        /* The path takes nothing else but OPTIONS. */
        CHECK(r.has_allow);
        CHECK_STR(r.allow, "OPTIONS");
        api_response_free(&r);
        CHECK_INT(api_server_stop(&reader), 0);
    }
    for (int i = 0; i < reader.arg_count; i++)
        free(reader.args[i]);
    api_server_cleanup(&writer);
    char command[300];
    snprintf(command, sizeof command, "rm -rf '%s'", dir);
    CHECK_INT(system(command), 0);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    return harness_main(argc, argv, "bundles");
}
