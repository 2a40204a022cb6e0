/*
 * test_query_keys: the channel keys of a transform query (every key form,
 * unmatched keys and strict, conflicting keys), node-only requests, a figure
 * by name, and refused requests.
 */
#include "cache.h"
#include "catalog.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"
#include "query.h"
#include "query_docs.h"
#include "sha256.h"
#include "uri.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- channel keys ------------------------------------------------------- */

#define KEYS_PATH "/data/test/Keys.dsf"
#define KEYS_DOC                                                                                   \
    HEAD "'node_library':["                                                                        \
         "{'id':'F','name':'FigName','type':'figure'},"                                            \
         "{'id':'k1','name':'n1','type':'bone','parent':'#F'},"                                    \
         "{'id':'k2','name':'nameTwo','type':'bone','parent':'#F'},"                               \
         "{'id':'k3','type':'bone','parent':'#F'},"                                                \
         "{'id':'k4','type':'bone','parent':'#F'},"                                                \
         "{'id':'k5','type':'bone','parent':'#F'},"                                                \
         "{'id':'k6','type':'bone','parent':'#F'},"                                                \
         "{'id':'k7','name':'seven','type':'bone','parent':'#F'},"                                 \
         "{'id':'k8','name':'eight','type':'bone','parent':'#F'},"                                 \
         "{'id':'k9 sp','type':'bone','parent':'#F'},"                                             \
         "{'id':'k10','name':'ten','type':'bone','parent':'#k1'},"                                 \
         "{'id':'k11','name':'eleven','type':'bone','parent':'#k10'},"                             \
         "{'id':'k12','type':'bone','parent':'#F'},"                                               \
         "{'id':'k13','type':'bone','parent':'#F'},"                                               \
         "{'id':'k15','name':'k1','type':'bone','parent':'#F'},"                                   \
         "{'id':'k16','name':'k2','type':'bone','parent':'#F'}]}"

TEST(every_channel_key_form)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, KEYS_PATH, KEYS_DOC);
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Keys.dsf#F','strict':true,'channels':{"
                                  "'k1?translation/x':1,"
                                  "'nameTwo?translation/x':2,"
                                  "'/data/test/Keys.dsf#k3?translation/x':3,"
                                  "'/DATA/TEST/keys.DSF#k4?translation/x':4,"
                                  "'#k5?translation/x':5,"
                                  "'k6:#k6?translation/x':6,"
                                  "'name://@selection/seven:?translation/x/value':7,"
                                  "'id://@selection/k8:?translation/x':8,"
                                  "'k9%20sp?translation/x':9,"
                                  "'name://@selection/n1/ten:?translation/x':10,"
                                  "'name://@selection/eleven:?translation/x/value':11,"
                                  "'/data/test/Keys.dsf#k12?scale/general':2,"
                                  "'k13?general_scale/value':3,"
                                  "'name://@selection:?translation/z/value':100}}");
    if (a != NULL) {
        CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 0);
        CHECK_POS(a, "F", 0, 0, 100, 0);
        char id[8];
        for (int i = 1; i <= 8; i++) {
            snprintf(id, sizeof id, "k%d", i);
            const double want[3] = {i, 0, 100};
            fixture_check_array_at(__FILE__, __LINE__, a, id, "position", want, 3, 0);
        }
        CHECK_POS(a, "k9 sp", 9, 0, 100, 0);
        CHECK_POS(a, "k10", 11, 0, 100, 0); /* under k1 */
        CHECK_POS(a, "k11", 22, 0, 100, 0); /* under k10: a descendant, not a child */
        CHECK_SCALE_DIAG(a, "k12", 2, 2, 2, 0);
        CHECK_SCALE_DIAG(a, "k13", 3, 3, 3, 0);
        /* "k1?" and "nameTwo?" picked ids before names: k15 (named k1) and k16 untouched */
        CHECK_POS(a, "k15", 0, 0, 100, 0);
        CHECK_POS(a, "k16", 0, 0, 100, 0);
        const json_t *k9 = fixture_entry(a, "k9 sp");
        if (k9 != NULL)
            CHECK_STR(fixture_text(k9, "uri"), "/data/test/Keys.dsf#k9%20sp");
    }
    json_decref(a);
    /* a NODE key names by name when no id matches; the id wins when both do */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Keys.dsf#F','channels':{"
                          "'k2?translation/y':5,'seven?translation/y':7}}");
    if (a != NULL) {
        CHECK_POS(a, "k2", 0, 5, 0, 0);
        CHECK_POS(a, "k16", 0, 0, 0, 0);
        CHECK_POS(a, "k7", 0, 7, 0, 0);
    }
    json_decref(a);
    fixture_close(&t);
}

/* Two files of many bones whose ids, names and file paths share their
 * first eight bytes and more: every key by id, by name and by file and id
 * finds its own bone (the rig's key indexes sort by prefix first, then by
 * the whole text, and a wrong order would lose keys to the binary search). */
#define PREFIX_BONES 150

/* Bone `number` of file `letter`: most share a long prefix; every third is
 * short, and in file A sorts after file B's (z... against a...), so that
 * (file, id) pairs do not sort as their ids do. */
static void prefix_id(char *out, size_t size, char letter, int number)
{
    if (number % 3 == 0)
        (void)snprintf(out, size, "%c%03d", letter == 'A' ? 'z' : 'a', number);
    else
        (void)snprintf(out, size, "SharedPrefixBone%c%03d", letter, number);
}

static char *prefix_file(const char *path, char bone_letter, const char *parent)
{
    size_t cap = 256 + PREFIX_BONES * 160, used = 0;
    char *text = malloc(cap);
    if (text == NULL)
        return NULL;
    used += (size_t)snprintf(text + used, cap - used,
                             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                             "\"node_library\":[",
                             path);
    if (parent == NULL)
        used += (size_t)snprintf(text + used, cap - used, "{\"id\":\"F\",\"type\":\"figure\"},");
    for (int i = 0; i < PREFIX_BONES; i++) {
        char id[40];
        prefix_id(id, sizeof id, bone_letter, (i * 37) % PREFIX_BONES);
        used += (size_t)snprintf(text + used, cap - used,
                                 "%s{\"id\":\"%s\",\"name\":\"SharedPrefixName%c%03d\","
                                 "\"type\":\"bone\",\"parent\":\"%s#F\"}",
                                 i > 0 ? "," : "", id, bone_letter, (i * 53) % PREFIX_BONES,
                                 parent != NULL ? parent : "");
    }
    (void)snprintf(text + used, cap - used, "]}");
    return text;
}

TEST(keys_find_every_bone_where_texts_share_long_prefixes)
{
    struct fixture t;
    if (fixture_open(&t) != 0)
        return;
    char *a = prefix_file("/data/test/SharedPrefixFileA.dsf", 'A', NULL);
    char *b =
        prefix_file("/data/test/SharedPrefixFileB.dsf", 'B', "/data/test/SharedPrefixFileA.dsf");
    CHECK(a != NULL && b != NULL);
    if (a == NULL || b == NULL)
        goto out;
    CHECK_INT(fixture_ingest_text(&t, "/data/test/SharedPrefixFileA.dsf", a), 0);
    CHECK_INT(fixture_ingest_text(&t, "/data/test/SharedPrefixFileB.dsf", b), 0);
    json_t *channels = json_object();
    for (int i = 0; i < PREFIX_BONES; i++) {
        char key[160], id[40];
        prefix_id(id, sizeof id, 'A', i);
        (void)snprintf(key, sizeof key, "%s?translation/x", id);
        json_object_set_new(channels, key, json_real(i));
        (void)snprintf(key, sizeof key,
                       "name://@selection/SharedPrefixNameA%03d:?translation/y/value", i);
        json_object_set_new(channels, key, json_real(i));
        prefix_id(id, sizeof id, 'B', i);
        (void)snprintf(key, sizeof key, "/data/test/SharedPrefixFileB.dsf#%s?translation/x", id);
        json_object_set_new(channels, key, json_real(1000 + i));
        prefix_id(id, sizeof id, 'A', i);
        (void)snprintf(key, sizeof key, "/data/test/SharedPrefixFileA.dsf#%s?translation/z", id);
        json_object_set_new(channels, key, json_real(2000 + i));
    }
    json_t *answer = fixture_query(&t, json_pack("{s:s, s:b, s:o}", "figure",
                                                 "/data/test/SharedPrefixFileA.dsf#F", "strict", 1,
                                                 "channels", channels));
    CHECK(answer != NULL);
    for (int i = 0; answer != NULL && i < PREFIX_BONES; i++) {
        char id[40];
        int number = (i * 37) % PREFIX_BONES;
        prefix_id(id, sizeof id, 'A', number);
        CHECK_MSG(fixture_coordinate(answer, id, 0) == (double)number, "%s x", id);
        /* The bone at position i is named by (i * 53) % PREFIX_BONES. */
        CHECK_MSG(fixture_coordinate(answer, id, 1) == (double)((i * 53) % PREFIX_BONES), "%s y",
                  id);
        CHECK_MSG(fixture_coordinate(answer, id, 2) == 2000.0 + number, "%s z", id);
        prefix_id(id, sizeof id, 'B', number);
        CHECK_MSG(fixture_coordinate(answer, id, 0) == 1000.0 + number, "%s x", id);
    }
    json_decref(answer);
out:
    free(a);
    free(b);
    fixture_close(&t);
}

TEST(unmatched_keys_and_strict)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, KEYS_PATH, KEYS_DOC);
    const char *keys = "'Nope?rotation/x':1,'/data/other.dsf#k1?rotation/x':1,"
                       "'name://@selection/nobody:?rotation/x':1,'#nobody?rotation/x':1,"
                       "'id://@selection/seven:?rotation/x':1,'k1?rotation/x':10";
    char request[1024];
    snprintf(request, sizeof request, "{'figure':'/data/test/Keys.dsf#F','channels':{%s}}", keys);
    json_t *a = QUERY_OK(t.cache, request);
    if (a != NULL) {
        json_t *unmatched = json_object_get(a, "unmatched");
        CHECK_INT(json_array_size(unmatched), 5);
        const char *want[] = {"Nope?rotation/x", "/data/other.dsf#k1?rotation/x",
                              "name://@selection/nobody:?rotation/x", "#nobody?rotation/x",
                              "id://@selection/seven:?rotation/x"};
        for (int w = 0; w < 5; w++) {
            bool found = false;
            size_t i;
            json_t *entry;
            json_array_foreach(unmatched, i, entry)
            {
                found = found || strcmp(json_string_value(entry), want[w]) == 0;
            }
            CHECK_MSG(found, "%s not listed as unmatched", want[w]);
        }
        CHECK_QUAT(a, "k1", sin(5 * DEG), 0, 0, cos(5 * DEG), 1e-12);
    }
    json_decref(a);
    snprintf(request, sizeof request,
             "{'figure':'/data/test/Keys.dsf#F','strict':true,'channels':{%s}}", keys);
    struct err err;
    fixture_query_error_at(__FILE__, __LINE__, t.cache, NULL, request, ERR_UNPROCESSABLE,
                           "unmatched-channel-keys", &err);
    json_t *listed = err.extra != NULL ? json_object_get(err.extra, "unmatched") : NULL;
    CHECK(json_is_array(listed));
    CHECK_INT(json_array_size(listed), 5);
    err_free(&err);
    /* strict with every key matched is fine */
    json_decref(QUERY_OK(t.cache, "{'figure':'/data/test/Keys.dsf#F','strict':true,"
                                  "'channels':{'k1?rotation/x':10}}"));
    fixture_close(&t);
}

TEST(conflicting_keys)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    QUERY_ERROR(
        t.cache, NULL,
        "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':90,'#A?rotation/z':45}}",
        ERR_INVALID, "conflicting-channel-keys");
    QUERY_ERROR(t.cache, NULL,
                "{'figure':'/data/test/Fig.dsf#F','channels':{'A?scale/general':2,"
                "'A?general_scale/value':3}}",
                ERR_INVALID, "conflicting-channel-keys");
    QUERY_ERROR(t.cache, NULL,
                "{'figure':'/data/test/Fig.dsf#F','channels':{'name://@selection:?rotation/x':1,"
                "'F?rotation/x/value':2}}",
                ERR_INVALID, "conflicting-channel-keys");
    QUERY_ERROR(t.cache, NULL,
                "{'figure':'/data/test/Fig.dsf#F','channels':{'boneB?rotation/y':1,"
                "'/DATA/test/FIG.dsf#B?rotation/y':2}}",
                ERR_INVALID, "conflicting-channel-keys");
    /* different axes of one node do not conflict */
    json_decref(QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','channels':{"
                                  "'A?rotation/z':90,'#A?rotation/x':1}}"));
    fixture_close(&t);
}

TEST(nodes_only_requests)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    json_t *a =
        QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B'],'channels':{'A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 1);
        CHECK_POS(a, "B", -100, 100, 0, 0);
        CHECK_MATRIX(a, "B", B_MATRIX, 0);
    }
    json_decref(a);
    /* parents before children, whatever the request order */
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B','/data/test/Fig.dsf#A'],"
                          "'channels':{'#A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 2);
        CHECK_INT(fixture_index(a, "A"), 0);
        CHECK_INT(fixture_index(a, "B"), 1);
        CHECK_POS(a, "A", 0, 100, 0, 0);
        CHECK_POS(a, "B", -100, 100, 0, 0);
    }
    json_decref(a);
    /* @selection is the root of the hierarchy */
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B'],'strict':true,"
                          "'channels':{'name://@selection:?translation/x':5}}");
    if (a != NULL)
        CHECK_POS(a, "B", 5, 200, 0, 0);
    json_decref(a);
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B'],'strict':true,"
                          "'channels':{'name://@selection/boneA:?rotation/z':90}}");
    if (a != NULL)
        CHECK_POS(a, "B", -100, 100, 0, 0);
    json_decref(a);
    /* figure + nodes: just those nodes, the figure as context */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','nodes':['/data/test/Fig.dsf#B'],"
                          "'strict':true,'channels':{'#A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 1);
        CHECK_POS(a, "B", -100, 100, 0, 0);
    }
    json_decref(a);
    /* "#ID" node URIs are read against the figure's file */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','nodes':['#B']}");
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 1);
        CHECK_POS(a, "B", 0, 200, 0, 0);
    }
    json_decref(a);
    /* a node given twice is answered once */
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B','/DATA/test/fig.dsf#B']}");
    if (a != NULL)
        CHECK_INT(fixture_node_count(a), 1);
    json_decref(a);
    fixture_close(&t);
}

TEST(figure_by_name_and_subtree)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    /* the name scheme finds a node by name; the figure may be any node */
    json_t *a = QUERY_OK(t.cache, "{'figure':'name:/data/test/Fig.dsf#boneA','strict':true,"
                                  "'channels':{'name://@selection:?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 2);
        CHECK(fixture_entry(a, "F") == NULL);
        CHECK_POS(a, "A", 0, 100, 0, 0);
        CHECK_POS(a, "B", -100, 100, 0, 0);
    }
    json_decref(a);
    fixture_close(&t);
}

TEST(request_errors)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    QUERY_ERROR(t.cache, NULL, "[1]", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'nodes':[]}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','extra':1}", ERR_INVALID,
                "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':5}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'nodes':'/data/test/Fig.dsf#F'}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'nodes':[5]}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':[]}", ERR_INVALID,
                "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','clamp':1}", ERR_INVALID,
                "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','strict':'yes'}", ERR_INVALID,
                "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':'90'}}",
                ERR_INVALID, "invalid-channel-value");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':null}}",
                ERR_INVALID, "invalid-channel-value");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':{'A':1}}", ERR_INVALID,
                "invalid-channel-key");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/w':1}}",
                ERR_INVALID, "unknown-property");
    QUERY_ERROR(t.cache, NULL, "{'figure':'#F'}", ERR_INVALID, "invalid-uri");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf'}", ERR_INVALID, "invalid-uri");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Nope.dsf#F'}", ERR_NOT_FOUND,
                "file-not-found");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#Nope'}", ERR_NOT_FOUND,
                "node-not-found");
    QUERY_ERROR(t.cache, NULL, "{'nodes':['/data/test/Fig.dsf#f']}", ERR_NOT_FOUND,
                "node-not-found");
    fixture_close(&t);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "query_keys");
}
